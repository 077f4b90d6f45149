//! The paper's experiments (§IV, DESIGN §9): reorientation trials at every corner of the
//! workspace grid, with flat-table against support-pin intermediate placements, and sweeps
//! of pin length, grasp density and object scale.
//!
//! - [`ExperimentSpec`]: what to run; [`run`] runs every trial in parallel (rayon) and
//!   returns them in a fixed order, so a seed gives the same table at any thread count.
//! - [`Trial`]: one request and what the planner made of it; [`Summary`] and [`GridCell`]:
//!   the figures per setting and per grid corner.
//! - [`output::write_all`]: `trials.csv`, `summary.csv`, `grid.csv` and the PNG plots.
//!
//! A trial draws its start and goal placements (uniform over the part's planar placements)
//! and yaws (uniform in [0, 2π)) from a generator seeded by (seed, object, corner, trial
//! index), so planar and pin runs, and every sweep value, see the same requests. The
//! intermediate spot, and with the pin the pin itself, stand at the configured offset from
//! the corner (20 cm to the robot's left, as in the paper). Success means the planner finds
//! a sequence; the length is the number of intermediate placements.

mod draws;
pub mod output;
mod plots;
pub mod shard;
mod spec;
mod summary;

use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, bail};
use cell_config::CellConfig;
use cell_robot::RobotModel;
use rayon::prelude::*;

use crate::collision::{CollisionWorld, Fixtures};
use crate::graph::{PartPlan, PartSettings};
use crate::plan::{CellModel, PlanRequest, Search, SupportMode, plan_sequence};
pub use draws::draw;
pub use spec::{ExperimentSpec, GridPoint, Parameter, Results, Setting, Shard, Trial, grid_points};
use spec::{Job, job_list, setting_keys};
pub use summary::{FAILURE_CODES, GridCell, Summary, grid_cells, summarize};

/// Reports progress: called once with the trial count, then once per finished trial.
pub trait Progress: Sync {
    fn start(&self, trials: u64);
    fn advance(&self);
}

/// No progress output (tests, libraries).
pub struct Silent;

impl Progress for Silent {
    fn start(&self, _: u64) {}
    fn advance(&self) {}
}

/// Runs `spec` on the first arm of `config`.
pub fn run(
    config: &CellConfig,
    robot: RobotModel,
    spec: &ExperimentSpec,
    progress: &dyn Progress,
) -> anyhow::Result<Results> {
    spec.check()?;
    let started = Instant::now();
    let cell = CellModel::new(config, robot, &config.arms[0]);
    let base = PartSettings::from_config(config);

    // Precompute every (object, value) once, in parallel; every shard does all of them,
    // so each can write the whole summary's part figures.
    let wanted = setting_keys(spec);
    let prepared: Vec<(Setting, Arc<PartPlan>)> = wanted
        .par_iter()
        .map(|(object, value)| prepare(spec, &base, &cell, object, *value))
        .collect::<anyhow::Result<_>>()?;
    let (settings, parts): (Vec<Setting>, Vec<Arc<PartPlan>>) = prepared.into_iter().unzip();

    let points = grid_points(&config.workspace, spec.stride);
    let jobs: Vec<Job> = job_list(spec, &points)
        .into_iter()
        .enumerate()
        .filter(|(k, _)| spec.shard.holds(*k))
        .map(|(_, job)| job)
        .collect();
    progress.start(jobs.len() as u64);
    let trials: Vec<Trial> = jobs
        .par_iter()
        .map(|job| {
            let trial = run_trial(spec, &cell, (&settings, &parts), job);
            progress.advance();
            trial
        })
        .collect();
    Ok(Results {
        spec: spec.clone(),
        settings,
        parts,
        trials,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// One object at one sweep value (`value`, or the cell's settings): its placements and
/// grasps computed under `base` changed by that value, with what a summary reports of them.
fn prepare(
    spec: &ExperimentSpec,
    base: &PartSettings,
    cell: &CellModel,
    object: &str,
    value: Option<f64>,
) -> anyhow::Result<(Setting, Arc<PartPlan>)> {
    let mut s = base.clone();
    match (spec.parameter, &value) {
        (Parameter::PinLength, Some(v)) => s.pin.length_m = *v,
        (Parameter::GraspDensity, Some(v)) => s.grasp.density = *v as u32,
        (Parameter::Scale, Some(v)) => s.scale = *v,
        _ => {}
    }
    let t = Instant::now();
    let part = PartPlan::compute(object, &s, &cell.gripper)
        .with_context(|| format!("preparing `{object}`"))?;
    if part.planar.is_empty() {
        bail!("`{object}` has no stable planar placement, so no trial can start on it");
    }
    let setting = Setting {
        object: object.to_string(),
        value,
        pin_length_m: s.pin.length_m,
        planar_placements: part.planar.len(),
        pin_placements: part.pin.len(),
        grasps: part.grasps.len(),
        precompute_ms: t.elapsed().as_secs_f64() * 1e3,
    };
    Ok((setting, Arc::new(part)))
}

/// One trial of `job`: a random start and goal at its grid point, the pin (if any) at the
/// point's intermediate spot, the sequence searched (no motion).
fn run_trial(
    spec: &ExperimentSpec,
    cell: &CellModel,
    (settings, parts): (&[Setting], &[Arc<PartPlan>]),
    job: &Job,
) -> Trial {
    let offset = cell.params.intermediate_offset_m;
    let Job {
        setting: k,
        support,
        point,
        index,
    } = *job;
    let (setting, part) = (&settings[k], &parts[k]);
    let pin_sweep_planar = spec.parameter == Parameter::PinLength && support == SupportMode::Planar;
    let (start, goal) = draw(spec.seed, &setting.object, &point, index, part);
    let spot = [point.x_m + offset[0], point.y_m + offset[1]];
    let fixtures = Fixtures {
        pin_xy_m: (support != SupportMode::Planar).then_some(spot),
        pin_length_m: setting.pin_length_m,
        ..cell.fixtures
    };
    let world = CollisionWorld::new(&cell.robot, &cell.gripper, &fixtures);
    let request = PlanRequest {
        start,
        goal,
        support,
        planar_spot_xy: Some(spot),
        start_kind: crate::placement::PlacementKind::Planar,
    };
    let mut search = Search::default();
    let result = plan_sequence(part, cell, &world, &request, &mut search);
    let stats = search.stats;
    Trial {
        object: setting.object.clone(),
        parameter: spec.parameter,
        value: if pin_sweep_planar {
            None
        } else {
            setting.value
        },
        support,
        point,
        index,
        start,
        goal,
        success: result.is_ok(),
        reason: result.as_ref().err().map(|e| e.code()),
        regrasps: result.as_ref().ok().map(|p| p.regrasps()),
        graph_nodes: stats.nodes,
        graph_edges: stats.edges,
        searches: stats.searches,
        removed_edges: stats.removed_edges,
        moments_checked: stats.moments_checked,
        build_ms: stats.build_ms,
        search_ms: stats.search_ms,
    }
}

#[cfg(test)]
mod tests;
