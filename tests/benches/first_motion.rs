//! Request-to-first-motion latency of `cell/plan`: from sending a placement request to the
//! executor's first tick of that plan, with real planner and executor processes. Run with
//! `cargo bench -p cell-tests --bench first_motion` (after `cargo build --release
//! --workspace`, which builds the binaries it spawns).

use std::time::{Duration, Instant};

use cell_ipc::services::{self, create_node};
use cell_ipc::{PlanEventKind, ServiceNames};
use cell_tests::{l_request, unique_root};

const RUNS: u64 = 10;

fn main() {
    let root = unique_root("first-motion");
    let processes = cell_tests::Terminated(vec![
        cell_tests::spawn_executor(&root),
        cell_tests::spawn_planner(&root),
    ]);
    std::thread::sleep(Duration::from_millis(800));
    let names = ServiceNames::new(&root);
    let node = create_node("first-motion-bench").expect("node");
    let client = services::plan_client(&node, &names).expect("client");
    let state = services::state_subscriber(&node, &names, "arm1").expect("state");
    let (mut to_planned, mut to_motion) = (Vec::new(), Vec::new());
    for id in 1..=RUNS {
        // Alternate between two tasks so every plan starts from where the last one ended.
        let request = if id % 2 == 1 {
            l_request(id, "l", 0.4, -0.15)
        } else {
            l_request(id, "l", 0.45, -0.1)
        };
        let sent = Instant::now();
        let pending = client.send(&request).expect("send");
        let mut planned = None;
        let mut moving = None;
        let mut done = false;
        while !done && sent.elapsed() < Duration::from_secs(60) {
            while let Some(r) = pending.receive().expect("receive") {
                match r.payload().validate().expect("event").0 {
                    PlanEventKind::Planned => planned = planned.or(Some(sent.elapsed())),
                    k if k.is_terminal() => done = true,
                    _ => {}
                }
            }
            if moving.is_none()
                && let Some(s) = state.latest().expect("state")
                && s.payload().active_plan_id == id
            {
                moving = Some(sent.elapsed());
            }
            std::hint::spin_loop();
        }
        if let (Some(p), Some(m)) = (planned, moving) {
            to_planned.push(p.as_secs_f64() * 1e3);
            to_motion.push(m.as_secs_f64() * 1e3);
        }
    }
    drop(processes);
    let summary = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            return "no samples".to_string();
        }
        format!(
            "min {:.1} ms, median {:.1} ms, max {:.1} ms ({} runs)",
            v[0],
            v[v.len() / 2],
            v[v.len() - 1],
            v.len()
        )
    };
    println!("request → planned event:     {}", summary(to_planned));
    println!("request → first motion tick: {}", summary(to_motion));
}
