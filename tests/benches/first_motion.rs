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

use cell_tests::latency::{first_motion, summary};
use cell_tests::unique_root;

/// Timed requests after the warm-up one.
const RUNS: u64 = 40;

/// (warm-up to first motion, to planned, to first motion) in ms with the binaries in
/// `baseline` (or this build's).
fn measure(baseline: Option<&Path>) -> (Option<f64>, Vec<f64>, Vec<f64>) {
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
    let (mut to_planned, mut to_motion) = first_motion(&root, RUNS + 1);
    drop(processes);
    // Runs that never moved are left out: the warm-up is the first only if none was.
    let warm_up = (to_motion.len() as u64 == RUNS + 1).then(|| {
        to_planned.remove(0);
        to_motion.remove(0)
    });
    (warm_up, to_planned, to_motion)
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn report(label: &str, (warm_up, to_planned, to_motion): &(Option<f64>, Vec<f64>, Vec<f64>)) {
    println!("{label}");
    match warm_up {
        Some(ms) => println!("  first request (part precomputed): {ms:.1} ms to first motion"),
        None => println!("  a request never moved: no warm-up figure"),
    }
    println!(
        "  request → planned event:     {}",
        summary(to_planned.clone(), "ms")
    );
    println!(
        "  request → first motion tick: {}",
        summary(to_motion.clone(), "ms")
    );
}

fn main() {
    let this = measure(None);
    report("this build", &this);
    if let Ok(dir) = std::env::var("FIRST_MOTION_BASELINE") {
        let baseline = measure(Some(Path::new(&dir)));
        report(&format!("baseline binaries in {dir}"), &baseline);
        println!(
            "first motion median: this build {:.2} ms, baseline {:.2} ms ({:.1}x faster)",
            median(&this.2),
            median(&baseline.2),
            median(&baseline.2) / median(&this.2)
        );
    }
}
