//! cell-bridge refuses a cell it has nothing to carry for, saying how to fix the file.
//! (An integration test of this package also makes `cargo test` build the `cell-bridge`
//! binary that the two-host process test starts.)

use std::process::Command;

#[test]
fn a_cell_without_remote_arms_is_refused_naming_the_key() {
    let out = Command::new(env!("CARGO_BIN_EXE_cell-bridge"))
        .args(["--side", "planner"])
        .output()
        .expect("run cell-bridge");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("[bridge] remote_arms"), "{stderr}");
}
