//! The default `cell run` with the physics cell and with the exact hand, in one run:
//! wall time and each task's outcome and measured error, alternating the two so the
//! machine's load falls on both alike. `cargo bench -p cell-tests --bench physics_run`.

use std::time::Instant;

const ROUNDS: usize = 3;

fn run(physics: bool) -> (f64, Vec<String>) {
    let dir = cell_tests::scratch_dir("physics-run-bench");
    let cell = dir.join("cell.toml");
    std::fs::write(&cell, format!("[physics]\nenabled = {physics}\n")).unwrap();
    let started = Instant::now();
    let (code, stdout, stderr) = cell_tests::run_to_end(
        cell_tests::cell_command("cell")
            .args(["run", "--no-log", "--config"])
            .arg(&cell)
            .args(["--root", &cell_tests::unique_root("physics-run-bench")]),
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
    let mut walls = [Vec::new(), Vec::new()];
    let mut last_rows = [Vec::new(), Vec::new()];
    for _ in 0..ROUNDS {
        for (k, physics) in [true, false].into_iter().enumerate() {
            let (wall, rows) = run(physics);
            walls[k].push(wall);
            last_rows[k] = rows;
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let on = median(&mut walls[0]);
    let off = median(&mut walls[1]);
    println!("default cell run, {ROUNDS} rounds each, median wall time:");
    println!("  physics on:  {on:.2} s");
    println!("  physics off: {off:.2} s  (on / off = {:.3})", on / off);
    for (k, name) in ["physics on", "physics off"].iter().enumerate() {
        println!("{name}, last round:");
        for row in &last_rows[k] {
            println!("  {row}");
        }
    }
}
