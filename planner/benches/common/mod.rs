//! What the planner's benches share: the seeded random requests they plan.

use cell_config::{DEFAULT_TASKS_TOML, parse_tasks};
use cell_planner::motion::MotionPlan;
use cell_planner::plan::{PlanRequest, RequestPlanner, SupportMode, TablePose};
use rand::Rng;
use rand::rngs::StdRng;

/// Requests per object.
pub const REQUESTS: usize = 60;
/// The requests' seed, the same for every object.
pub const SEED: u64 = 17;

/// A mixed-support request between two random table poses of two random planar
/// placements (out of `planar`).
pub fn random_request(rng: &mut StdRng, planar: usize) -> PlanRequest {
    let mut pose = || TablePose {
        x_m: rng.random_range(0.3..0.7),
        y_m: rng.random_range(-0.3..0.3),
        yaw_rad: rng.random_range(0.0..std::f64::consts::TAU),
        placement: rng.random_range(0..planar),
    };
    PlanRequest {
        start: pose(),
        goal: pose(),
        support: SupportMode::Mixed,
        planar_spot_xy: None,
        start_kind: cell_planner::placement::PlacementKind::Planar,
    }
}

/// The default task list's motions as `cell run` plans them, each task from where the one
/// before left the arm, the first from home; by task name.
pub fn default_tasks(planner: &mut RequestPlanner) -> Vec<(String, MotionPlan)> {
    let tasks = parse_tasks(DEFAULT_TASKS_TOML, "tasks.toml").expect("default tasks");
    let mut at = planner.cell.home;
    let mut out = Vec::new();
    for task in &tasks {
        let Some(from) = task.from else { continue };
        let pose = |p: [f64; 4]| TablePose {
            x_m: p[0],
            y_m: p[1],
            yaw_rad: p[2],
            placement: p[3] as usize,
        };
        let request = PlanRequest {
            start: pose(from),
            goal: pose(task.to),
            support: match task.support.as_str() {
                "planar" => SupportMode::Planar,
                "pin" => SupportMode::Pin,
                _ => SupportMode::Mixed,
            },
            planar_spot_xy: None,
            start_kind: cell_planner::placement::PlacementKind::Planar,
        };
        let report = planner
            .plan_from(&task.object, task.scale, &request, true, &at)
            .expect("plan");
        if let Some(Ok(motion)) = report.motion {
            if let Some(last) = motion.moves.last().and_then(|m| m.waypoints.last()) {
                at = last.positions;
            }
            out.push((task.name.clone(), motion));
        }
    }
    out
}
