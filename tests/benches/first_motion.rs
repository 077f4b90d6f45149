//! Request-to-first-motion latency of `cell/plan`: from sending a placement request to the
//! executor's first tick of that plan, with real planner and executor processes. Run with
//! `cargo bench -p cell-tests --bench first_motion` (after `cargo build --release
//! --workspace`, which builds the binaries it spawns).
//!
//! The first request of a part includes its precomputation (placements, grasps, their
//! physics verdicts), which a serving planner does once per part: it is reported on its
//! own line, and the figures are of the requests after it. `FIRST_MOTION_BASELINE=DIR`
//! runs the same requests in the same run with the `planner` and `executor` binaries in
//! DIR (an older build; this build's where DIR lacks one) and prints the ratio of the
//! medians.

use std::path::{Path, PathBuf};
use std::time::Duration;

use cell_tests::latency::{FirstMotion, first_motions, summary};
use cell_tests::unique_root;

/// Timed requests after the warm-up one.
const RUNS: u64 = 40;

/// The warm-up's time to first motion (ms) and the timed runs, with the binaries in
/// `baseline` (or this build's).
fn measure(baseline: Option<&Path>) -> (Option<f64>, Vec<FirstMotion>) {
    let root = unique_root("first-motion");
    let older = |name: &str| baseline.map(|dir| dir.join(name)).filter(|p| p.exists());
    let spawn = |path: PathBuf, args: &[&str]| {
        std::process::Command::new(&path)
            .args(args)
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {}: {e}", path.display()))
    };
    let serve = match older("planner") {
        Some(path) => spawn(path, &["serve", "--root", &root]),
        None => cell_tests::spawn_planner(&root),
    };
    let execute = match older("executor") {
        Some(path) => spawn(path, &["--arm", "arm1", "--root", &root]),
        None => cell_tests::spawn_executor(&root),
    };
    let processes = cell_tests::Terminated(vec![execute, serve]);
    std::thread::sleep(Duration::from_millis(800));
    let mut runs = first_motions(&root, RUNS + 1);
    drop(processes);
    // Runs that never moved are left out: the warm-up is the first only if none was.
    let warm_up = (runs.len() as u64 == RUNS + 1).then(|| runs.remove(0).motion_ms);
    (warm_up, runs)
}

fn median(runs: &[FirstMotion]) -> f64 {
    let mut v: Vec<f64> = runs.iter().map(|r| r.motion_ms).collect();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// One figure of a run.
type Field = fn(&FirstMotion) -> f64;

fn report(label: &str, (warm_up, runs): &(Option<f64>, Vec<FirstMotion>)) {
    println!("{label}");
    match warm_up {
        Some(ms) => println!("  first request (part precomputed): {ms:.1} ms to first motion"),
        None => println!("  a request never moved: no warm-up figure"),
    }
    let of = |f: Field| runs.iter().map(f).filter(|v| v.is_finite()).collect();
    let rows: [(&str, Field); 5] = [
        ("first move out (planner's own)", |r| {
            r.first_move_ms.unwrap_or(f64::NAN)
        }),
        ("planning (the planner's own)", |r| r.planning_ms),
        ("request → planned event", |r| r.planned_ms),
        ("request → first motion tick", |r| r.motion_ms),
        ("planned event → first tick", |r| {
            r.motion_ms - r.planned_ms
        }),
    ];
    for (what, f) in rows {
        println!("  {what:<30} {}", summary(of(f), "ms"));
    }
}

fn main() {
    let this = measure(None);
    report("this build", &this);
    if let Ok(dir) = std::env::var("FIRST_MOTION_BASELINE") {
        let baseline = measure(Some(Path::new(&dir)));
        report(&format!("baseline binaries in {dir}"), &baseline);
        println!(
            "first motion median: this build {:.2} ms, baseline {:.2} ms ({:.1}x as fast)",
            median(&this.1),
            median(&baseline.1),
            median(&baseline.1) / median(&this.1)
        );
    }
}
