//! Planner figures: precompute per object, per-request planning with and without motion,
//! and the lazy two-layer search against an eager baseline that checks every grasp of
//! every node up front (what the two-layer graph avoids), and the motion's time by move
//! kind. Run with `cargo bench -p cell-planner --bench planning` (`CELL_BENCH_NO_JERK=1`
//! for the motion without its jerk limits, `CELL_BENCH_BLEND_RAD=0.05` for blended detours).

mod common;

use std::time::Instant;

use cell_config::CellConfig;
use cell_planner::graph::{PartPlan, PartSettings};
use cell_planner::object::catalogue;
use cell_planner::plan::{PlanRequest, RequestPlanner, build_graph, moment};
use cell_robot::{GripperModel, RobotModel};
use common::{REQUESTS, SEED, default_tasks, random_request};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// Requests timed against the eager baseline (it is slow by design).
const EAGER_REQUESTS: usize = 5;

fn percentile(values: &mut [f64], p: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    values[((values.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let mut config = CellConfig::default();
    // `CELL_BENCH_NO_JERK=1`: the motion timed for speed and acceleration alone, to see
    // what the jerk limits cost.
    if std::env::var_os("CELL_BENCH_NO_JERK").is_some() {
        config.robot.jerk_limits_rad_s3 = [f64::INFINITY; 6];
        println!("jerk limits off (CELL_BENCH_NO_JERK)");
    }
    // `CELL_BENCH_BLEND_RAD=0.05`: detours blended within that tolerance (the default
    // cell stops at every corner), to see what blending buys.
    if let Some(tolerance) = std::env::var("CELL_BENCH_BLEND_RAD")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
    {
        config.planner.blend_tolerance_rad = tolerance;
        println!("detours blended within {tolerance} rad (CELL_BENCH_BLEND_RAD)");
    }
    let robot = RobotModel::builtin().expect("builtin robot");
    let gripper = GripperModel::new(config.gripper.clone());
    let settings = PartSettings::from_config(&config);
    println!(
        "planner benchmark: {REQUESTS} seeded random mixed-support requests per object, release build"
    );
    print_header();
    let mut failures = Vec::new();
    let mut by_kind = MotionByKind::default();
    for name in catalogue::NAMES {
        // Precompute, best of 3 (first run also warms caches).
        let precompute = (0..3)
            .map(|_| {
                let t = Instant::now();
                let part = PartPlan::compute(name, &settings, &gripper).expect("part");
                (t.elapsed().as_secs_f64() * 1e3, part)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .expect("three runs");
        let (precompute_ms, part) = precompute;

        let mut planner = RequestPlanner::new(&config, robot.clone(), &config.arms[0]);
        planner.part(name, settings.scale).expect("part");
        let mut rng = StdRng::seed_from_u64(SEED);
        let requests: Vec<PlanRequest> = (0..REQUESTS)
            .map(|_| random_request(&mut rng, part.planar.len()))
            .collect();
        let (mut sequence_ms, mut motion_ms, mut ok) = (Vec::new(), Vec::new(), 0);
        let mut reasons: std::collections::BTreeMap<&str, usize> = Default::default();
        for r in &requests {
            let t = Instant::now();
            let report = planner.plan(name, settings.scale, r, false).expect("plan");
            sequence_ms.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            let report_motion = planner.plan(name, settings.scale, r, true).expect("plan");
            motion_ms.push(t.elapsed().as_secs_f64() * 1e3);
            if let Some(Ok(motion)) = &report_motion.motion {
                by_kind.add(motion, report_motion.timings.motion_ms);
            }
            ok += usize::from(report.success() && report_motion.success());
            if let Some(reason) = report_motion.reason_code() {
                *reasons.entry(reason).or_default() += 1;
            }
        }

        let (lazy_total, eager_total) = lazy_and_eager(&part, &planner, &requests);
        println!(
            "{:<6} {:>7.2} ms {:>6} {:>5} {:>6} | {:>6.2} ms {:>6.2} ms | {:>6.2} ms {:>6.2} ms | {:>6.1} ms {:>6.1} ms {:>6.1}x | {:>2}/{}",
            name,
            precompute_ms,
            part.grasps.len(),
            part.planar.len(),
            part.pin.len(),
            percentile(&mut sequence_ms.clone(), 0.5),
            percentile(&mut sequence_ms, 0.9),
            percentile(&mut motion_ms.clone(), 0.5),
            percentile(&mut motion_ms, 0.9),
            lazy_total / EAGER_REQUESTS as f64,
            eager_total / EAGER_REQUESTS as f64,
            eager_total / lazy_total.max(1e-9),
            ok,
            REQUESTS
        );
        failures.push(format!("{name}: {reasons:?}"));
    }
    println!("failed requests by reason:");
    for line in failures {
        println!("  {line}");
    }
    println!(
        "seq = sequence only (graph + lazy search + IK/collision at moments); mot = sequence + timed, collision-checked motion"
    );
    println!(
        "lazy / eager = mean ms per request of the lazy search vs checking every node's grasps first (baseline)"
    );
    by_kind.print();
    print_default_tasks(&config, &robot);
    cost_choice(&config, &robot, &settings);
}

/// The default tasks' motion as `cell run` plans it: the arm's moves, and with the
/// gripper's dwells.
fn print_default_tasks(config: &CellConfig, robot: &RobotModel) {
    let mut planner = RequestPlanner::new(config, robot.clone(), &config.arms[0]);
    let tasks = default_tasks(&mut planner);
    let cycle_s: f64 = tasks.iter().map(|(_, m)| m.duration_s()).sum();
    let motion_s: f64 = tasks
        .iter()
        .flat_map(|(_, m)| &m.moves)
        .filter(|m| m.path.len() > 1)
        .filter_map(|m| m.waypoints.last())
        .map(|w| w.time_s)
        .sum();
    println!(
        "default tasks: {} planned, arm moving {motion_s:.3} s, {cycle_s:.3} s with the gripper's dwells",
        tasks.len()
    );
}

/// Each move kind's count and total time over the planned requests' motions, and the
/// motion planning time per move.
#[derive(Default)]
struct MotionByKind {
    kinds: std::collections::BTreeMap<&'static str, (usize, f64)>,
    moves: usize,
    motion_ms: f64,
}

impl MotionByKind {
    fn add(&mut self, motion: &cell_planner::motion::MotionPlan, motion_ms: f64) {
        for m in &motion.moves {
            let entry = self.kinds.entry(m.kind.name()).or_default();
            entry.0 += 1;
            entry.1 += m.waypoints.last().map_or(0.0, |w| w.time_s);
        }
        self.moves += motion.moves.len();
        self.motion_ms += motion_ms;
    }

    fn print(&self) {
        println!("motion time by move kind over the planned requests:");
        let total: f64 = self.kinds.values().map(|k| k.1).sum();
        for (kind, (count, seconds)) in &self.kinds {
            println!("  {kind:<9} {count:>5} moves {seconds:>9.3} s");
        }
        println!(
            "  all       {:>5} moves {total:>9.3} s; motion planning {:.3} ms per move",
            self.moves,
            self.motion_ms / self.moves.max(1) as f64
        );
    }
}

/// The table's column names.
fn print_header() {
    println!(
        "{:<6} {:>10} {:>6} {:>5} {:>6} | {:>9} {:>9} | {:>9} {:>9} | {:>9} {:>9} {:>7} | {:>5}",
        "object",
        "precompute",
        "grasps",
        "plan.",
        "pin",
        "seq p50",
        "seq p90",
        "mot p50",
        "mot p90",
        "lazy",
        "eager",
        "ratio",
        "ok"
    );
}

/// Total ms of the lazy search on the first [`EAGER_REQUESTS`] requests, and of the eager
/// baseline that checks every (node, grasp) moment before searching.
fn lazy_and_eager(
    part: &PartPlan,
    planner: &RequestPlanner,
    requests: &[PlanRequest],
) -> (f64, f64) {
    let (mut lazy_total, mut eager_total) = (0.0, 0.0);
    for r in requests.iter().take(EAGER_REQUESTS) {
        let t = Instant::now();
        let _ = cell_planner::plan::plan_sequence(
            part,
            &planner.cell,
            &planner.cell.world,
            r,
            &mut Default::default(),
        );
        lazy_total += t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        if let Ok(graph) = build_graph(part, &planner.cell, &planner.cell.world, r) {
            for node in &graph.nodes {
                for g in part.grasp_set(node.kind, node.placement).iter() {
                    let _ = moment(
                        &planner.cell,
                        &planner.cell.world,
                        &part.object.solid,
                        &node.world,
                        &part.grasps[g],
                    );
                }
            }
        }
        eager_total += t.elapsed().as_secs_f64() * 1e3;
    }
    (lazy_total, eager_total)
}

/// Requests per object in the cost comparison.
const COST_REQUESTS: usize = 20;
/// Plans compared per request.
const ALTERNATIVES: usize = 3;

/// The cheapest of [`ALTERNATIVES`] plans (`RequestPlanner::alternatives`) against the first
/// the search finds (fewest placements): the execution time it saves on the first
/// [`COST_REQUESTS`] requests of each object that plan, and the planning time it costs.
fn cost_choice(config: &CellConfig, robot: &RobotModel, settings: &PartSettings) {
    println!(
        "\ncost-based choice: cheapest of {ALTERNATIVES} plans vs the first found, on the first {COST_REQUESTS} requests of each object (same seed)"
    );
    println!(
        "{:<6} | {:>4} | {:>10} {:>10} {:>7} {:>8} | {:>11} {:>11} {:>6}",
        "object", "ok", "first s", "cheapest s", "saved", "best", "first ms", "cheap. ms", "ratio"
    );
    for name in catalogue::NAMES {
        let mut planner = RequestPlanner::new(config, robot.clone(), &config.arms[0]);
        let (part, _) = planner.part(name, settings.scale).expect("part");
        let mut rng = StdRng::seed_from_u64(SEED);
        let requests: Vec<PlanRequest> = (0..COST_REQUESTS)
            .map(|_| random_request(&mut rng, part.planar.len()))
            .collect();
        let (mut first_s, mut best_s, mut best_saving, mut ok) = (0.0, 0.0, 0.0_f64, 0);
        let (mut first_ms, mut cheapest_ms) = (Vec::new(), Vec::new());
        for r in &requests {
            let t = Instant::now();
            let first = planner.plan(name, settings.scale, r, true).expect("plan");
            let t_first = t.elapsed().as_secs_f64() * 1e3;
            let Some(Ok(motion)) = &first.motion else {
                continue;
            };
            let t = Instant::now();
            let found = planner
                .alternatives(name, settings.scale, r, ALTERNATIVES)
                .expect("plan");
            let t_cheapest = t.elapsed().as_secs_f64() * 1e3;
            let Some(Ok(cheapest)) = &found[0].1.motion else {
                continue;
            };
            ok += 1;
            first_s += motion.duration_s();
            best_s += cheapest.duration_s();
            best_saving = best_saving.max(1.0 - cheapest.duration_s() / motion.duration_s());
            first_ms.push(t_first);
            cheapest_ms.push(t_cheapest);
        }
        if ok == 0 {
            println!("{name:<6} | {ok:>4} | no request planned");
            continue;
        }
        let (p_first, p_cheapest) = (
            percentile(&mut first_ms, 0.5),
            percentile(&mut cheapest_ms, 0.5),
        );
        println!(
            "{:<6} | {:>4} | {:>10.1} {:>10.1} {:>6.1}% {:>7.1}% | {:>8.1} ms {:>8.1} ms {:>5.1}x",
            name,
            ok,
            first_s,
            best_s,
            100.0 * (1.0 - best_s / first_s),
            100.0 * best_saving,
            p_first,
            p_cheapest,
            p_cheapest / p_first
        );
    }
    println!(
        "first s / cheapest s = total execution time of the planned requests' motions; saved = 1 - cheapest/first over them, best = the largest saving on one request; ms = p50 planning time with motion"
    );
}
