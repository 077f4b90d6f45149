//! egm-sim refuses what a simulated controller cannot do, saying what to give instead.
//! (An integration test of this package also makes `cargo test` build the `egm-sim`
//! binary that the cell's EGM process tests start.)

use std::process::Command;

fn egm_sim(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_egm-sim"))
        .args(args)
        .output()
        .expect("run egm-sim");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn out_of_range_options_are_refused_with_the_range() {
    let (code, stderr) = egm_sim(&["--loss", "0.9"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("--loss 0.9 is out of range: give 0 … 0.5"),
        "{stderr}"
    );
    let (code, stderr) = egm_sim(&["--lag-ms", "500"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("--lag-ms 500"), "{stderr}");
    let (code, stderr) = egm_sim(&["--arm", "nobody"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("nobody"), "{stderr}");
}
