//! The `planner` binary starts and answers. Having an integration test here also makes
//! `cargo test --workspace` build the binary the cross-process tests in `tests/` spawn.

use std::process::Command;

#[test]
fn fk_of_the_zero_pose_prints_the_datasheet_flange() {
    let out = Command::new(env!("CARGO_BIN_EXE_planner"))
        .args(["fk", "--joints", "0,0,0,0,0,0"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("\"translation_m\":[0.515,0.0,0.712]"),
        "{text}"
    );
}
