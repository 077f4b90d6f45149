//! gripper-sim refuses options a simulated 2F-85 cannot take, saying what to give instead.
//! (An integration test of this package also makes `cargo test` build the `gripper-sim`
//! binary that the cell's gripper process tests start: without one, a fresh target
//! directory has no gripper-sim and those tests fail.)

use std::process::Command;

fn gripper_sim(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gripper-sim"))
        .args(args)
        .output()
        .expect("run gripper-sim");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_options_are_refused_with_what_to_give() {
    let (code, stderr) = gripper_sim(&["--activation-s", "90"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("--activation-s 90 is out of range: give 0 … 60"),
        "{stderr}"
    );
    let (code, stderr) = gripper_sim(&["--object-mm=-3"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("--object-mm -3 is not a width"), "{stderr}");
    let (code, stderr) = gripper_sim(&["--transport", "usb"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(r#"--transport "usb": give "tcp" or "rtu""#),
        "{stderr}"
    );
    let (code, stderr) = gripper_sim(&["--fault", "0x20"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("is not a gFLT code: give 1 … 15"),
        "{stderr}"
    );
    let (code, stderr) = gripper_sim(&["--arm", "nobody"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("nobody"), "{stderr}");
}
