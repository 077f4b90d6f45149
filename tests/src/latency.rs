//! Latency measurements the benches share.

use std::time::{Duration, Instant};

use cell_ipc::services::{self, create_node};
use cell_ipc::{PlanEventKind, ServiceNames};

use crate::l_request;

/// One request's times (ms): to the `planned` event, to the first `JointState` showing
/// the plan active, and the planner's own planning time as its event reports it.
#[derive(Debug, Clone, Copy)]
pub struct FirstMotion {
    pub planned_ms: f64,
    pub motion_ms: f64,
    pub planning_ms: f64,
    /// The planner's own time until the first move went out, as its `planned` event's
    /// text says it ("first move out after … ms"; `None` from a planner that sends a
    /// plan whole).
    pub first_move_ms: Option<f64>,
}

/// Times to the `planned` event and to the first `JointState` showing the plan active, in
/// ms, for `runs` L requests on `root`'s arm1 (alternating between two starts so every plan
/// starts where the last one ended). Runs whose plan never became active are left out.
pub fn first_motion(root: &str, runs: u64) -> (Vec<f64>, Vec<f64>) {
    let samples = first_motions(root, runs);
    (
        samples.iter().map(|s| s.planned_ms).collect(),
        samples.iter().map(|s| s.motion_ms).collect(),
    )
}

/// [`first_motion`] with each run's planning time.
pub fn first_motions(root: &str, runs: u64) -> Vec<FirstMotion> {
    let names = ServiceNames::new(root);
    let node = create_node("first-motion-bench").expect("node");
    let client = services::plan_client(&node, &names).expect("client");
    let state = services::state_subscriber(&node, &names, "arm1").expect("state");
    let mut samples = Vec::new();
    for id in 1..=runs {
        let request = if id % 2 == 1 {
            l_request(id, "l", 0.4, -0.15)
        } else {
            l_request(id, "l", 0.45, -0.1)
        };
        let sent = Instant::now();
        let pending = client.send(&request).expect("send");
        let mut planned = None;
        let (mut planning_s, mut first_move_ms) = (0.0, None);
        let mut moving = None;
        let mut done = false;
        while !done && sent.elapsed() < Duration::from_secs(60) {
            while let Some(r) = pending.receive().expect("receive") {
                match r.payload().validate().expect("event").0 {
                    PlanEventKind::Planned => {
                        planned = planned.or(Some(sent.elapsed()));
                        planning_s = r.payload().plan_time_s;
                        first_move_ms = first_move_out_ms(r.payload().text.to_display());
                    }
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
            // Polled every 50 µs, not spun: a spinning client takes one of this machine's
            // two cores from the planner and the executor it measures.
            std::thread::sleep(Duration::from_micros(50));
        }
        if let (Some(p), Some(m)) = (planned, moving) {
            samples.push(FirstMotion {
                planned_ms: p.as_secs_f64() * 1e3,
                motion_ms: m.as_secs_f64() * 1e3,
                planning_ms: planning_s * 1e3,
                first_move_ms,
            });
        }
    }
    samples
}

/// The ms of "first move out after … ms" in a `planned` event's text.
pub fn first_move_out_ms(text: &str) -> Option<f64> {
    let (_, after) = text.split_once("first move out after ")?;
    after.split_whitespace().next()?.parse().ok()
}

/// `min, median, max (n runs)` of values in `unit`.
pub fn summary(mut values: Vec<f64>, unit: &str) -> String {
    values.sort_by(f64::total_cmp);
    if values.is_empty() {
        return "no samples".to_string();
    }
    let n = values.len();
    let at = |q: f64| values[((n - 1) as f64 * q).round() as usize];
    format!(
        "min {:.2} {unit}, median {:.2} {unit}, p99 {:.2} {unit}, max {:.2} {unit} ({n} samples)",
        values[0],
        at(0.5),
        at(0.99),
        values[n - 1]
    )
}

/// Seconds since the Unix epoch: the one clock both "hosts" of one machine share.
pub fn wall_clock_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}
