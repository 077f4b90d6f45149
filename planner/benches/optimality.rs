//! How close the planner's motion comes to time-optimal: every move of the planning
//! bench's requests and of the default tasks, timed by the planner for speed and
//! acceleration, against the independent phase-plane search of
//! `cell_planner::motion::topp_reference` along the same path with the same limits; for
//! the default cell's limits and for a wrist allowed four times its speed per second,
//! detours blended within 0.05 rad.
//! Run with `cargo bench -p cell-planner --bench optimality` (`CELL_BENCH_STRIDE=N` for
//! every Nth request only).

mod common;

use std::collections::BTreeMap;
use std::time::Instant;

use cell_config::CellConfig;
use cell_planner::kinematics::Joints;
use cell_planner::motion::MotionPlan;
use cell_planner::motion::timing::TimingLimits;
use cell_planner::motion::topp_reference::path_time;
use cell_planner::object::catalogue;
use cell_planner::plan::{PlanRequest, RequestPlanner};
use cell_robot::RobotModel;
use common::{REQUESTS, SEED, default_tasks, random_request};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rayon::prelude::*;

/// The blend tolerance the bench plans with (the default cell's is 0).
const BLEND_RAD: f64 = 0.05;

/// One move: where it came from, its kind, its path and the planner's time for it.
struct Timed {
    from: String,
    kind: &'static str,
    path: Vec<Joints>,
    seconds: f64,
}

fn main() {
    let stride: usize = std::env::var("CELL_BENCH_STRIDE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1)
        .max(1);
    println!(
        "optimality benchmark: the planning bench's {REQUESTS} requests per object (every \
         {stride}th) and the default tasks, release build"
    );
    let own = CellConfig::default();
    let mut faster = own.clone();
    let speed = RobotModel::builtin()
        .expect("builtin robot")
        .velocity_limits();
    // J4-J6 allowed 4x their speed per second instead of 2x.
    for (a, v) in faster
        .robot
        .acceleration_limits_rad_s2
        .iter_mut()
        .zip(speed)
        .skip(3)
    {
        *a = 4.0 * v;
    }
    for (label, mut config) in [("the cell's limits", own), ("wrist 4x", faster)] {
        // Speed and acceleration alone: the reference knows no jerk. Detours blended
        // (0.05 rad), so the curved paths are measured too.
        config.robot.jerk_limits_rad_s3 = [f64::INFINITY; 6];
        config.planner.blend_tolerance_rad = BLEND_RAD;
        let started = Instant::now();
        let (moves, limits) = planned_moves(&config, stride);
        let planned_s = started.elapsed().as_secs_f64();
        let started = Instant::now();
        let reference: Vec<f64> = moves
            .par_iter()
            .map(|m| path_time(&m.path, &limits))
            .collect();
        let reference_s = started.elapsed().as_secs_f64();
        println!(
            "\n{label}: {} moves (planned in {planned_s:.1} s, reference {reference_s:.1} s)",
            moves.len()
        );
        report(&moves, &reference);
    }
}

/// Every move with a path of the requests' and default tasks' motions under `config`,
/// and the limits they were timed with.
fn planned_moves(config: &CellConfig, stride: usize) -> (Vec<Timed>, TimingLimits) {
    let robot = RobotModel::builtin().expect("builtin robot");
    let scale = 1.0;
    let mut out = Vec::new();
    let mut keep = |from: String, motion: &MotionPlan| {
        for m in motion.moves.iter().filter(|m| m.path.len() >= 2) {
            out.push(Timed {
                from: from.clone(),
                kind: m.kind.name(),
                path: m.path.clone(),
                seconds: m.waypoints.last().map_or(0.0, |w| w.time_s),
            });
        }
    };
    for name in catalogue::NAMES {
        let mut planner = RequestPlanner::new(config, robot.clone(), &config.arms[0]);
        let (part, _) = planner.part(name, scale).expect("part");
        let mut rng = StdRng::seed_from_u64(SEED);
        let requests: Vec<PlanRequest> = (0..REQUESTS)
            .map(|_| random_request(&mut rng, part.planar.len()))
            .collect();
        for (k, request) in requests.iter().enumerate().step_by(stride) {
            let report = planner.plan(name, scale, request, true).expect("plan");
            if let Some(Ok(motion)) = &report.motion {
                keep(format!("{name} request {k}"), motion);
            }
        }
    }
    // The default tasks, each from where the one before left the arm.
    let mut planner = RequestPlanner::new(config, robot.clone(), &config.arms[0]);
    for (name, motion) in default_tasks(&mut planner) {
        keep(format!("task '{name}'"), &motion);
    }
    let params = &planner.cell.params;
    let limits = TimingLimits {
        speed_rad_s: planner.cell.robot.velocity_limits(),
        accel_rad_s2: params.acceleration_limits_rad_s2,
        jerk_rad_s3: params.jerk_limits_rad_s3,
        min_interval_s: params.min_waypoint_interval_s,
    };
    (out, limits)
}

/// The ratio of the planner's time to the reference's, by move kind and in all, and the
/// moves furthest from it.
fn report(moves: &[Timed], reference: &[f64]) {
    let mut kinds: BTreeMap<&str, (usize, f64, f64, f64, f64)> = BTreeMap::new();
    let (mut timed, mut best) = (0.0, 0.0);
    let mut ratios = Vec::new();
    for (m, r) in moves.iter().zip(reference).filter(|(_, r)| **r > 0.0) {
        let ratio = m.seconds / r;
        let k = kinds
            .entry(m.kind)
            .or_insert((0, 0.0, 0.0, f64::INFINITY, 0.0));
        k.0 += 1;
        k.1 += m.seconds;
        k.2 += r;
        k.3 = k.3.min(ratio);
        k.4 = k.4.max(ratio);
        timed += m.seconds;
        best += r;
        ratios.push((ratio, m));
    }
    println!(
        "  {:<9} {:>6} {:>10} {:>10} {:>8} {:>8} {:>8}",
        "kind", "moves", "planner s", "reference", "ratio", "min", "max"
    );
    for (kind, (n, t, r, low, high)) in &kinds {
        println!(
            "  {kind:<9} {n:>6} {t:>10.3} {r:>10.3} {:>8.4} {low:>8.4} {high:>8.4}",
            t / r
        );
    }
    let outside = ratios
        .iter()
        .filter(|(r, _)| !(0.99..=1.01).contains(r))
        .count();
    println!(
        "  all       {:>6} {timed:>10.3} {best:>10.3} {:>8.4}; {outside} moves outside 0.99-1.01",
        ratios.len(),
        timed / best
    );
    ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (ratio, m) in ratios.iter().take(2).chain(ratios.iter().rev().take(2)) {
        println!(
            "  {ratio:.4}x: {} {} ({} knots, {:.3} s)",
            m.from,
            m.kind,
            m.path.len(),
            m.seconds
        );
    }
}
