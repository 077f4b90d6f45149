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

pub mod output;
mod plots;

use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, bail};
use cell_config::CellConfig;
use cell_config::robot::RobotModel;
use rayon::prelude::*;

use crate::collision::{CollisionWorld, Fixtures};
use crate::graph::{PartPlan, PartSettings};
use crate::plan::{CellModel, PlanRequest, SupportMode, TablePose, plan_sequence_with_stats};

/// The setting a sweep varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parameter {
    /// No sweep: the cell file's settings.
    None,
    /// Pin length (m); planar trials do not depend on it and run once.
    PinLength,
    /// Rotations sampled about each grasp's jaw axis.
    GraspDensity,
    /// Object scale about its centre of mass (1.0 = 100 %).
    Scale,
}

impl Parameter {
    /// Column value and file-name part.
    pub fn name(self) -> &'static str {
        match self {
            Parameter::None => "none",
            Parameter::PinLength => "pin_length_m",
            Parameter::GraspDensity => "grasp_density",
            Parameter::Scale => "scale",
        }
    }

    /// Axis label of the sweep plots.
    pub fn label(self) -> &'static str {
        match self {
            Parameter::None => "",
            Parameter::PinLength => "pin length (mm)",
            Parameter::GraspDensity => "grasp density (directions)",
            Parameter::Scale => "object scale (%)",
        }
    }

    /// The values the paper sweeps.
    pub fn default_values(self) -> Vec<f64> {
        match self {
            Parameter::None => Vec::new(),
            Parameter::PinLength => vec![0.005, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06],
            Parameter::GraspDensity => (3..=8).map(f64::from).collect(),
            Parameter::Scale => vec![1.0, 1.2, 1.5, 1.8],
        }
    }

    /// `value` as shown on plots: millimetres, a count or per cent.
    pub fn display(self, value: f64) -> f64 {
        match self {
            Parameter::PinLength => value * 1e3,
            Parameter::Scale => value * 100.0,
            _ => value,
        }
    }

    fn check(self, value: f64) -> anyhow::Result<()> {
        let ok = match self {
            Parameter::None => true,
            Parameter::PinLength => value > 0.0 && value <= cell_config::PIN_LENGTH_MAX_M,
            Parameter::GraspDensity => (1.0..=64.0).contains(&value) && value.fract() == 0.0,
            Parameter::Scale => (0.1..=10.0).contains(&value),
        };
        if !value.is_finite() || !ok {
            let pin = format!(
                "a length in metres in (0, {}]",
                cell_config::PIN_LENGTH_MAX_M
            );
            let allowed = match self {
                Parameter::PinLength => pin.as_str(),
                Parameter::GraspDensity => "a whole number of directions from 1 to 64",
                Parameter::Scale => "a factor from 0.1 to 10 (1.0 = 100 %)",
                Parameter::None => "",
            };
            bail!(
                "{} value {value} is out of range: give {allowed}",
                self.name()
            );
        }
        Ok(())
    }
}

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentSpec {
    /// Built-in names or mesh paths.
    pub objects: Vec<String>,
    pub supports: Vec<SupportMode>,
    pub trials_per_point: usize,
    pub seed: u64,
    /// Use every `stride`-th grid corner along each axis (1 = all 336).
    pub stride: usize,
    pub parameter: Parameter,
    /// Sweep values; ignored without a sweep.
    pub values: Vec<f64>,
}

impl ExperimentSpec {
    fn check(&self) -> anyhow::Result<()> {
        if self.objects.is_empty() {
            bail!("no objects given: name at least one (or `all`)");
        }
        for (k, object) in self.objects.iter().enumerate() {
            if self.objects[..k].contains(object) {
                bail!("`{object}` is listed twice: name each object once");
            }
        }
        if self.supports.is_empty() {
            bail!("no supports given: use planar, pin and/or mixed");
        }
        if self.trials_per_point == 0 {
            bail!("trials per grid corner must be at least 1");
        }
        if self.stride == 0 {
            bail!("the grid stride must be at least 1 (1 = every corner)");
        }
        if self.parameter != Parameter::None && self.values.is_empty() {
            bail!("a {} sweep needs at least one value", self.parameter.name());
        }
        for &v in &self.values {
            self.parameter.check(v)?;
        }
        Ok(())
    }

    /// The sweep values, or one unnamed setting without a sweep.
    fn settings(&self) -> Vec<Option<f64>> {
        match self.parameter {
            Parameter::None => vec![None],
            _ => self.values.iter().copied().map(Some).collect(),
        }
    }
}

/// One corner of the workspace grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPoint {
    /// Index along x (0 = nearest the robot) and along y (0 = the robot's right).
    pub ix: usize,
    pub iy: usize,
    pub x_m: f64,
    pub y_m: f64,
}

/// The grid corners of the cell's workspace, every `stride`-th along each axis.
pub fn grid_points(config: &CellConfig, stride: usize) -> Vec<GridPoint> {
    let w = &config.workspace;
    let count = |[lo, hi]: [f64; 2]| ((hi - lo) / w.cell_size_m).round() as usize + 1;
    let (nx, ny) = (count(w.x_range_m), count(w.y_range_m));
    let mut out = Vec::new();
    for ix in (0..nx).step_by(stride.max(1)) {
        for iy in (0..ny).step_by(stride.max(1)) {
            out.push(GridPoint {
                ix,
                iy,
                x_m: w.x_range_m[0] + ix as f64 * w.cell_size_m,
                y_m: w.y_range_m[0] + iy as f64 * w.cell_size_m,
            });
        }
    }
    out
}

/// One request and its outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    pub object: String,
    pub parameter: Parameter,
    /// The sweep value; `None` without a sweep, and for planar trials of a pin sweep.
    pub value: Option<f64>,
    pub support: SupportMode,
    pub point: GridPoint,
    /// Index of the trial at its corner.
    pub index: usize,
    pub start: TablePose,
    pub goal: TablePose,
    pub success: bool,
    /// Failure code (`start_unreachable`, …), `None` on success.
    pub reason: Option<&'static str>,
    /// Intermediate placements of the found sequence.
    pub regrasps: Option<usize>,
    pub graph_nodes: usize,
    pub graph_edges: usize,
    pub searches: usize,
    pub removed_edges: usize,
    pub moments_checked: usize,
    pub build_ms: f64,
    pub search_ms: f64,
}

/// One object at one sweep value: its precomputed part and what it took.
pub struct Setting {
    pub object: String,
    pub value: Option<f64>,
    pub part: Arc<PartPlan>,
    pub pin_length_m: f64,
    pub precompute_ms: f64,
}

/// Everything one [`run`] produced.
pub struct Results {
    pub spec: ExperimentSpec,
    pub settings: Vec<Setting>,
    pub trials: Vec<Trial>,
    pub wall_s: f64,
}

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

    // Precompute every (object, value) once, in parallel.
    let wanted: Vec<(String, Option<f64>)> = spec
        .objects
        .iter()
        .flat_map(|o| spec.settings().into_iter().map(move |v| (o.clone(), v)))
        .collect();
    let settings: Vec<Setting> = wanted
        .par_iter()
        .map(|(object, value)| -> anyhow::Result<Setting> {
            let mut s = base.clone();
            match (spec.parameter, value) {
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
            Ok(Setting {
                object: object.clone(),
                value: *value,
                pin_length_m: s.pin.length_m,
                part: Arc::new(part),
                precompute_ms: t.elapsed().as_secs_f64() * 1e3,
            })
        })
        .collect::<anyhow::Result<_>>()?;

    let points = grid_points(config, spec.stride);
    let mut jobs = Vec::new();
    for (k, setting) in settings.iter().enumerate() {
        for &support in &spec.supports {
            // Planar trials never meet the pin: run them once per object in a pin sweep.
            let pin_free = support == SupportMode::Planar;
            if spec.parameter == Parameter::PinLength && pin_free {
                let first = settings.iter().position(|s| s.object == setting.object);
                if first != Some(k) {
                    continue;
                }
            }
            for point in &points {
                for index in 0..spec.trials_per_point {
                    jobs.push((k, support, *point, index));
                }
            }
        }
    }
    progress.start(jobs.len() as u64);
    let offset = cell.params.intermediate_offset_m;
    let trials: Vec<Trial> = jobs
        .par_iter()
        .map(|&(k, support, point, index)| {
            let setting = &settings[k];
            let pin_sweep_planar =
                spec.parameter == Parameter::PinLength && support == SupportMode::Planar;
            let (start, goal) = draw(spec.seed, &setting.object, &point, index, &setting.part);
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
            };
            let (result, stats) = plan_sequence_with_stats(&setting.part, &cell, &world, &request);
            progress.advance();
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
        })
        .collect();
    Ok(Results {
        spec: spec.clone(),
        settings,
        trials,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// The start and goal of trial `index` at `point`: placements uniform over the part's planar
/// placements, yaws uniform in [0, 2π).
pub fn draw(
    seed: u64,
    object: &str,
    point: &GridPoint,
    index: usize,
    part: &PartPlan,
) -> (TablePose, TablePose) {
    let mut rng = SplitMix64::new(
        [
            fnv1a(object.as_bytes()),
            point.ix as u64,
            point.iy as u64,
            index as u64,
        ]
        .into_iter()
        .fold(seed, |h, v| SplitMix64::new(h ^ v).next()),
    );
    let n = part.planar.len();
    let mut pose = || TablePose {
        x_m: point.x_m,
        y_m: point.y_m,
        placement: ((rng.unit() * n as f64) as usize).min(n - 1),
        yaw_rad: rng.unit() * std::f64::consts::TAU,
    };
    let start = pose();
    (start, pose())
}

/// Success rate and lengths of one (object, value, support).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub object: String,
    pub value: Option<f64>,
    pub support: SupportMode,
    pub trials: usize,
    pub successes: usize,
    /// Failures by reason code, in a fixed order.
    pub failures: Vec<(&'static str, usize)>,
    /// Mean intermediate placements over the successful trials.
    pub mean_regrasps: Option<f64>,
    pub mean_build_ms: f64,
    pub mean_search_ms: f64,
    pub p95_plan_ms: f64,
    pub mean_nodes: f64,
    pub mean_edges: f64,
}

impl Summary {
    pub fn success_rate(&self) -> f64 {
        self.successes as f64 / self.trials.max(1) as f64
    }
}

/// The failure codes a trial can end with, in the order the summaries list them.
pub const FAILURE_CODES: [&str; 5] = [
    "start_unreachable",
    "goal_unreachable",
    "no_common_grasp",
    "graph_disconnected",
    "invalid_request",
];

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// Groups the trials by (object, value, support), in the order they first appear.
pub fn summarize(trials: &[Trial]) -> Vec<Summary> {
    let mut keys: Vec<(&str, Option<f64>, SupportMode)> = Vec::new();
    for t in trials {
        let key = (t.object.as_str(), t.value, t.support);
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    keys.into_iter()
        .map(|(object, value, support)| {
            let group: Vec<&Trial> = trials
                .iter()
                .filter(|t| t.object == object && t.value == value && t.support == support)
                .collect();
            let mut plan_ms: Vec<f64> = group.iter().map(|t| t.build_ms + t.search_ms).collect();
            plan_ms.sort_by(f64::total_cmp);
            let p95 = plan_ms
                .get(((plan_ms.len() as f64 * 0.95).ceil() as usize).saturating_sub(1))
                .copied()
                .unwrap_or(0.0);
            Summary {
                object: object.to_string(),
                value,
                support,
                trials: group.len(),
                successes: group.iter().filter(|t| t.success).count(),
                failures: FAILURE_CODES
                    .iter()
                    .map(|&code| {
                        let n = group.iter().filter(|t| t.reason == Some(code)).count();
                        (code, n)
                    })
                    .collect(),
                mean_regrasps: mean(group.iter().filter_map(|t| t.regrasps.map(|r| r as f64))),
                mean_build_ms: mean(group.iter().map(|t| t.build_ms)).unwrap_or(0.0),
                mean_search_ms: mean(group.iter().map(|t| t.search_ms)).unwrap_or(0.0),
                p95_plan_ms: p95,
                mean_nodes: mean(group.iter().map(|t| t.graph_nodes as f64)).unwrap_or(0.0),
                mean_edges: mean(group.iter().map(|t| t.graph_edges as f64)).unwrap_or(0.0),
            }
        })
        .collect()
}

/// Success rate and mean length at one grid corner for one (object, value, support).
#[derive(Debug, Clone, PartialEq)]
pub struct GridCell {
    pub object: String,
    pub value: Option<f64>,
    pub support: SupportMode,
    pub point: GridPoint,
    pub trials: usize,
    pub successes: usize,
    pub mean_regrasps: Option<f64>,
}

/// Per-corner figures (the paper's spatial maps), in trial order.
pub fn grid_cells(trials: &[Trial]) -> Vec<GridCell> {
    let mut cells: Vec<GridCell> = Vec::new();
    let mut regrasp_sums: Vec<usize> = Vec::new();
    let mut index = std::collections::HashMap::new();
    for t in trials {
        let key = (
            t.object.as_str(),
            t.value.map(f64::to_bits),
            t.support.name(),
            t.point.ix,
            t.point.iy,
        );
        let k = *index.entry(key).or_insert_with(|| {
            cells.push(GridCell {
                object: t.object.clone(),
                value: t.value,
                support: t.support,
                point: t.point,
                trials: 0,
                successes: 0,
                mean_regrasps: None,
            });
            regrasp_sums.push(0);
            cells.len() - 1
        });
        cells[k].trials += 1;
        if let Some(r) = t.regrasps {
            cells[k].successes += 1;
            regrasp_sums[k] += r;
        }
    }
    for (c, sum) in cells.iter_mut().zip(regrasp_sums) {
        c.mean_regrasps = (c.successes > 0).then(|| sum as f64 / c.successes as f64);
    }
    cells
}

/// FNV-1a: a stable hash of the object's name for the trial seeds.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Steele, Lea and Flood's SplitMix64: small, fast and the same on every platform and
/// crate version, which keeps a seed's trials reproducible.
struct SplitMix64(u64);

impl SplitMix64 {
    fn new(seed: u64) -> Self {
        Self(seed)
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests;
