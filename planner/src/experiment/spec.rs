//! What an experiment is and what it gives: the [`ExperimentSpec`] (objects, supports,
//! trials, the sweep, the [`Shard`] it runs), the workspace grid, each [`Trial`] and the
//! [`Results`]. A leaf of `experiment`: [`super::run`] runs a spec, the other files write,
//! summarise, plot and merge its results.

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use anyhow::bail;
use serde::{Deserialize, Serialize};

use crate::graph::PartPlan;
use crate::plan::{SupportMode, TablePose};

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

    pub(super) fn check(self, value: f64) -> anyhow::Result<()> {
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
    /// The slice of the trial list to run ([`Shard::WHOLE`]: all of it).
    pub shard: Shard,
}

impl ExperimentSpec {
    pub(super) fn check(&self) -> anyhow::Result<()> {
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
        self.shard.check()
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
pub fn grid_points(w: &cell_config::WorkspaceConfig, stride: usize) -> Vec<GridPoint> {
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

/// One object at one sweep value: its part's figures and what precomputing it took.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Setting {
    pub object: String,
    pub value: Option<f64>,
    pub pin_length_m: f64,
    pub planar_placements: usize,
    pub pin_placements: usize,
    pub grasps: usize,
    pub precompute_ms: f64,
}

/// Everything one [`run`] produced (or a [`shard::merge`] of shards' runs).
pub struct Results {
    pub spec: ExperimentSpec,
    pub settings: Vec<Setting>,
    /// The precomputed part of each setting, in the same order; empty after a merge.
    pub parts: Vec<Arc<PartPlan>>,
    /// The trials of the spec's shard, in the order of the whole run's trial list.
    pub trials: Vec<Trial>,
    pub wall_s: f64,
}

/// One trial of the run's list, before it runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Job {
    /// Index into the settings (objects × sweep values, in that order).
    pub(super) setting: usize,
    pub(super) support: SupportMode,
    pub(super) point: GridPoint,
    pub(super) index: usize,
}

/// The (object, sweep value) settings of `spec`, in the order of its results.
pub(super) fn setting_keys(spec: &ExperimentSpec) -> Vec<(String, Option<f64>)> {
    spec.objects
        .iter()
        .flat_map(|o| spec.settings().into_iter().map(move |v| (o.clone(), v)))
        .collect()
}

/// The whole run's trial list in its fixed order, whatever the shard.
pub(super) fn job_list(spec: &ExperimentSpec, points: &[GridPoint]) -> Vec<Job> {
    let keys = setting_keys(spec);
    let mut jobs = Vec::new();
    for (k, (object, _)) in keys.iter().enumerate() {
        for &support in &spec.supports {
            // Planar trials never meet the pin: run them once per object in a pin sweep.
            let pin_free = support == SupportMode::Planar;
            if spec.parameter == Parameter::PinLength && pin_free {
                let first = keys.iter().position(|(o, _)| o == object);
                if first != Some(k) {
                    continue;
                }
            }
            for point in points {
                for index in 0..spec.trials_per_point {
                    jobs.push(Job {
                        setting: k,
                        support,
                        point: *point,
                        index,
                    });
                }
            }
        }
    }
    jobs
}

/// The I-th (from 1) of `count` slices of a run's trial list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole run.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Whether trial `k` of the whole run's list is in this slice.
    pub fn holds(self, k: usize) -> bool {
        k % self.count == self.index - 1
    }

    pub(super) fn check(self) -> anyhow::Result<()> {
        if self.count == 0 || self.index == 0 || self.index > self.count {
            bail!("shard {self} does not exist: give I/N with 1 ≤ I ≤ N (e.g. 1/4 … 4/4)");
        }
        Ok(())
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = || format!("`{text}` is not a shard: give I/N, e.g. 3/8 for the third of eight");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let shard = Shard {
            index: i.trim().parse().map_err(|_| bad())?,
            count: n.trim().parse().map_err(|_| bad())?,
        };
        shard.check().map_err(|e| e.to_string())?;
        Ok(shard)
    }
}
