//! The default `cell run` with the physics cell and with the exact hand, in one run:
//! wall time and each task's outcome, plan time and measured error, alternating the cases
//! so the machine's load falls on all alike. The physics cell runs twice a round: with an
//! empty verdict cache (the planner checks every pin placement in physics) and with the
//! cache the first run left (it reads the verdicts). `cargo bench -p cell-tests --bench
//! physics_run`.

use std::time::Instant;

const ROUNDS: usize = 3;

fn run(physics: bool, cache: &std::path::Path) -> (f64, Vec<String>) {
    let dir = cell_tests::scratch_dir("physics-run-bench");
    let cell = dir.join("cell.toml");
    std::fs::write(&cell, format!("[physics]\nenabled = {physics}\n")).unwrap();
    let started = Instant::now();
    let (code, stdout, stderr) = cell_tests::run_to_end(
        cell_tests::cell_command("cell")
            .args(["run", "--no-log", "--config"])
            .arg(&cell)
            .args(["--root", &cell_tests::unique_root("physics-run-bench")])
            .env("REGRASP_CELL_CACHE", cache),
    );
    let wall = started.elapsed().as_secs_f64();
    assert_eq!(code, 0, "cell run failed:\n{stdout}\n{stderr}");
    let rows = stdout
        .lines()
        .skip_while(|l| !l.starts_with("task "))
        .take_while(|l| !l.contains("tasks succeeded"))
        .skip(1)
        .map(str::to_string)
        .collect();
    (wall, rows)
}

fn main() {
    const CASES: [&str; 3] = [
        "physics on, empty verdict cache",
        "physics on, verdicts cached",
        "physics off (exact hand), verdicts cached",
    ];
    let mut walls = [Vec::new(), Vec::new(), Vec::new()];
    let mut last_rows = [Vec::new(), Vec::new(), Vec::new()];
    for round in 0..ROUNDS {
        let cache = std::env::temp_dir().join(format!(
            "physics-run-bench-cache-{}-{round}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&cache);
        for (k, physics) in [true, true, false].into_iter().enumerate() {
            let (wall, rows) = run(physics, &cache);
            walls[k].push(wall);
            last_rows[k] = rows;
        }
        let _ = std::fs::remove_dir_all(&cache);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let medians: Vec<f64> = walls.iter_mut().map(median).collect();
    println!("default cell run, {ROUNDS} rounds each, median wall time:");
    for (name, wall) in CASES.iter().zip(&medians) {
        println!(
            "  {name:<42} {wall:.2} s  (/ physics off = {:.3})",
            wall / medians[2]
        );
    }
    for (name, rows) in CASES.iter().zip(&last_rows) {
        println!("{name}, last round:");
        for row in rows {
            println!("  {row}");
        }
    }
}
