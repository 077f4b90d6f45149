//! Request-to-first-motion latency of `cell/plan`: from sending a placement request to the
//! executor's first tick of that plan, with real planner and executor processes. Run with
//! `cargo bench -p cell-tests --bench first_motion` (after `cargo build --release
//! --workspace`, which builds the binaries it spawns).

use std::time::Duration;

use cell_tests::latency::{first_motion, summary};
use cell_tests::unique_root;

const RUNS: u64 = 10;

fn main() {
    let root = unique_root("first-motion");
    let processes = cell_tests::Terminated(vec![
        cell_tests::spawn_executor(&root),
        cell_tests::spawn_planner(&root),
    ]);
    std::thread::sleep(Duration::from_millis(800));
    let (to_planned, to_motion) = first_motion(&root, RUNS);
    drop(processes);
    println!("request → planned event:     {}", summary(to_planned, "ms"));
    println!("request → first motion tick: {}", summary(to_motion, "ms"));
}
