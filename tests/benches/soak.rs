//! The long chaos soak: `cell soak` for SOAK_MINUTES (default 30) on the default cell,
//! its report printed as it comes. `cargo bench -p cell-tests --bench soak`.

fn main() {
    let minutes = std::env::var("SOAK_MINUTES").unwrap_or_else(|_| "30".to_string());
    let seed = std::env::var("SOAK_SEED").unwrap_or_else(|_| "2026".to_string());
    println!("cell soak --minutes {minutes} --seed {seed}");
    let status = cell_tests::cell_command("cell")
        .args(["soak", "--minutes", &minutes, "--seed", &seed])
        .args(["--root", &cell_tests::unique_root("soak-bench")])
        .stderr(std::process::Stdio::null())
        .status()
        .expect("running cell soak");
    assert!(status.success(), "the soak failed: see its report above");
}
