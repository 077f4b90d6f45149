//! The `cell` and `executor` binaries start and answer. Having integration tests here also
//! makes `cargo test --workspace` build the binaries the cross-process tests spawn.

use std::process::Command;

#[test]
fn cell_config_check_accepts_the_embedded_default() {
    let out = Command::new(env!("CARGO_BIN_EXE_cell"))
        .args(["config", "check"])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stdout)
            .starts_with("ok: the embedded default cell is a valid cell")
    );
}

#[test]
fn executor_refuses_a_bad_rate_before_touching_shared_memory() {
    let out = Command::new(env!("CARGO_BIN_EXE_executor"))
        .args(["--arm", "arm1", "--rate", "5000"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--rate 5000 is outside 10 … 2000 Hz"));
}
