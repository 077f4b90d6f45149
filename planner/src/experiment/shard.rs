//! Sweeps split across machines: `--shard I/N` runs the I-th of N disjoint slices of the
//! trial list, and [`merge`] joins the shards' output folders into what one run writes.
//!
//! A trial's request depends only on (seed, object, corner, index) and its outcome only on
//! the request and the cell, so a trial gives the same row in any shard. The slices are
//! round-robin over the whole run's trial list (trial k goes to shard k mod N + 1), which
//! spreads every object and support over all shards and keeps them about equally long.
//!
//! Each run writes `experiment.json` beside its tables: the spec, its shard, a fingerprint
//! of the cell file, the workspace grid and the parts' figures. The merge checks that the
//! shards agree on all of it and that each of 1..N is there once with exactly its slice.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use cell_config::{CellConfig, WorkspaceConfig};
use serde::{Deserialize, Serialize};

pub use super::spec::Shard;
use super::spec::{
    ExperimentSpec, GridPoint, Job, Parameter, Results, Setting, Trial, grid_points, job_list,
    setting_keys,
};
use super::summary::FAILURE_CODES;
use crate::plan::{SupportMode, TablePose};

/// The file each run writes beside its tables.
pub const MANIFEST: &str = "experiment.json";
/// Bumped when the manifest or `trials.csv` changes meaning.
const FORMAT: u32 = 1;

/// What `experiment.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Manifest {
    format: u32,
    objects: Vec<String>,
    supports: Vec<String>,
    trials_per_point: usize,
    seed: u64,
    stride: usize,
    parameter: String,
    values: Vec<f64>,
    shard: Shard,
    /// Trials of the whole run, over all shards.
    total_trials: usize,
    /// FNV-1a of the cell file as the run read it (after defaults).
    config_fingerprint: String,
    workspace: WorkspaceConfig,
    settings: Vec<Setting>,
    /// The shards a merged folder was made from (empty for a run).
    merged_from: Vec<PathBuf>,
}

impl Manifest {
    /// Everything two shards of one run must agree on, as (name, value) for the message.
    fn run_identity(&self) -> Vec<(&'static str, String)> {
        vec![
            ("format", self.format.to_string()),
            ("objects", self.objects.join(",")),
            ("supports", self.supports.join(",")),
            ("trials per corner", self.trials_per_point.to_string()),
            ("seed", self.seed.to_string()),
            ("stride", self.stride.to_string()),
            ("sweep", self.parameter.clone()),
            ("sweep values", format!("{:?}", self.values)),
            ("shard count", self.shard.count.to_string()),
            ("total trials", self.total_trials.to_string()),
            ("cell file", self.config_fingerprint.clone()),
            ("workspace", format!("{:?}", self.workspace)),
        ]
    }

    fn spec(&self) -> anyhow::Result<ExperimentSpec> {
        let supports = self
            .supports
            .iter()
            .map(|s| support_named(s))
            .collect::<anyhow::Result<_>>()?;
        let parameter = [
            Parameter::None,
            Parameter::PinLength,
            Parameter::GraspDensity,
            Parameter::Scale,
        ]
        .into_iter()
        .find(|p| p.name() == self.parameter)
        .with_context(|| format!("unknown sweep `{}`", self.parameter))?;
        Ok(ExperimentSpec {
            objects: self.objects.clone(),
            supports,
            trials_per_point: self.trials_per_point,
            seed: self.seed,
            stride: self.stride,
            parameter,
            values: self.values.clone(),
            shard: self.shard,
        })
    }
}

fn support_named(name: &str) -> anyhow::Result<SupportMode> {
    [SupportMode::Planar, SupportMode::Pin, SupportMode::Mixed]
        .into_iter()
        .find(|s| s.name() == name)
        .with_context(|| format!("unknown support `{name}`"))
}

fn fingerprint(config: &CellConfig) -> anyhow::Result<String> {
    let text = serde_json::to_string(config).context("serializing the cell file")?;
    let hash = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    Ok(format!("{hash:016x}"))
}

/// Writes `experiment.json` for `results`, run on `config`; returns its path.
pub fn write_manifest(
    dir: &Path,
    results: &Results,
    config: &CellConfig,
) -> anyhow::Result<PathBuf> {
    let spec = &results.spec;
    let points = grid_points(&config.workspace, spec.stride);
    let manifest = Manifest {
        format: FORMAT,
        objects: spec.objects.clone(),
        supports: spec.supports.iter().map(|s| s.name().to_string()).collect(),
        trials_per_point: spec.trials_per_point,
        seed: spec.seed,
        stride: spec.stride,
        parameter: spec.parameter.name().to_string(),
        values: spec.values.clone(),
        shard: spec.shard,
        total_trials: job_list(spec, &points).len(),
        config_fingerprint: fingerprint(config)?,
        workspace: config.workspace.clone(),
        settings: results.settings.clone(),
        merged_from: Vec::new(),
    };
    save(dir, &manifest)
}

fn save(dir: &Path, manifest: &Manifest) -> anyhow::Result<PathBuf> {
    let path = dir.join(MANIFEST);
    let text = serde_json::to_string_pretty(manifest).context("serializing the manifest")?;
    std::fs::write(&path, text + "\n").with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

fn load(dir: &Path) -> anyhow::Result<Manifest> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "reading {}: is {} the --out folder of a `planner experiment` run?",
            path.display(),
            dir.display()
        )
    })?;
    let manifest: Manifest = serde_json::from_str(&text)
        .with_context(|| format!("{} is not an experiment manifest", path.display()))?;
    if manifest.format != FORMAT {
        bail!(
            "{} has format {}; this planner reads format {FORMAT}: re-run that shard with this planner",
            path.display(),
            manifest.format
        );
    }
    Ok(manifest)
}

/// A trial's identity within its run.
type TrialKey = (String, Option<u64>, &'static str, usize, usize, usize);

fn key_of(t: &Trial) -> TrialKey {
    (
        t.object.clone(),
        t.value.map(f64::to_bits),
        t.support.name(),
        t.point.ix,
        t.point.iy,
        t.index,
    )
}

/// Reads the trials of a `trials.csv` written for `spec` on the grid `points`.
fn read_trials(
    path: &Path,
    spec: &ExperimentSpec,
    points: &[GridPoint],
) -> anyhow::Result<Vec<Trial>> {
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let header = reader.headers()?.clone();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .with_context(|| format!("{} has no `{name}` column", path.display()))
    };
    let names: Vec<&str> = ["object", "value", "support", "ix", "iy"]
        .into_iter()
        .chain(super::output::TRIAL_COLUMNS)
        .collect();
    let at: HashMap<&str, usize> = names
        .iter()
        .map(|&n| column(n).map(|k| (n, k)))
        .collect::<anyhow::Result<_>>()?;
    let mut trials = Vec::new();
    for (line, record) in reader.records().enumerate() {
        let record = record.with_context(|| format!("reading {}", path.display()))?;
        let row = Row {
            path,
            line: line + 2,
            record: &record,
            at: &at,
        };
        trials.push(row.trial(spec, points)?);
    }
    Ok(trials)
}

/// One line of a `trials.csv`: its file and line number, its fields, and each column's
/// place.
struct Row<'a> {
    path: &'a Path,
    line: usize,
    record: &'a csv::StringRecord,
    at: &'a HashMap<&'a str, usize>,
}

impl Row<'_> {
    /// The trial the line holds, on the grid `points` of a run of `spec`.
    fn trial(&self, spec: &ExperimentSpec, points: &[GridPoint]) -> anyhow::Result<Trial> {
        let (path, row, record, at) = (self.path, self.line, self.record, self.at);
        let field = |name: &str| record.get(at[name]).unwrap_or("");
        let number = |name: &str| -> anyhow::Result<usize> {
            field(name).parse().with_context(|| {
                format!(
                    "{} line {row}: `{name}` is `{}`, not a count",
                    path.display(),
                    field(name)
                )
            })
        };
        let real = |name: &str| -> anyhow::Result<f64> {
            field(name).parse().with_context(|| {
                format!(
                    "{} line {row}: `{name}` is `{}`, not a number",
                    path.display(),
                    field(name)
                )
            })
        };
        let (ix, iy) = (number("ix")?, number("iy")?);
        let point = *points
            .iter()
            .find(|p| p.ix == ix && p.iy == iy)
            .with_context(|| {
                format!(
                    "{} line {row}: corner ({ix}, {iy}) is not on the grid",
                    path.display()
                )
            })?;
        let pose = |placement: &str, yaw: &str| -> anyhow::Result<TablePose> {
            Ok(TablePose {
                x_m: point.x_m,
                y_m: point.y_m,
                yaw_rad: real(yaw)?,
                placement: number(placement)?,
            })
        };
        let reason = match field("reason") {
            "" => None,
            code => Some(
                *FAILURE_CODES
                    .iter()
                    .find(|c| **c == code)
                    .with_context(|| {
                        format!("{} line {row}: unknown reason `{code}`", path.display())
                    })?,
            ),
        };
        Ok(Trial {
            object: field("object").to_string(),
            parameter: spec.parameter,
            value: match field("value") {
                "" => None,
                _ => Some(real("value")?),
            },
            support: support_named(field("support"))
                .with_context(|| format!("{} line {row}", path.display()))?,
            point,
            index: number("trial")?,
            start: pose("start_placement", "start_yaw_rad")?,
            goal: pose("goal_placement", "goal_yaw_rad")?,
            success: field("success") == "true",
            reason,
            regrasps: match field("regrasps") {
                "" => None,
                _ => Some(number("regrasps")?),
            },
            graph_nodes: number("graph_nodes")?,
            graph_edges: number("graph_edges")?,
            searches: number("searches")?,
            removed_edges: number("removed_edges")?,
            moments_checked: number("moments_checked")?,
            build_ms: real("build_ms")?,
            search_ms: real("search_ms")?,
        })
    }
}

/// A merged run: its results and the workspace its plots are drawn on.
pub struct Merged {
    pub results: Results,
    pub workspace: WorkspaceConfig,
    manifest: Manifest,
}

impl Merged {
    /// Writes the merged folder's `experiment.json` (as of one whole run, with the shards
    /// it came from); returns its path.
    pub fn write_manifest(&self, dir: &Path) -> anyhow::Result<PathBuf> {
        save(dir, &self.manifest)
    }
}

/// Joins the output folders of the shards of one run into that run's results.
pub fn merge(dirs: &[PathBuf]) -> anyhow::Result<Merged> {
    if dirs.is_empty() {
        bail!("no shard folders given: name the --out folders of every shard");
    }
    let manifests: Vec<Manifest> = dirs
        .iter()
        .map(|d| load(d))
        .collect::<anyhow::Result<_>>()?;
    check_shards(dirs, &manifests)?;
    let first = &manifests[0];
    let count = first.shard.count;
    let whole = ExperimentSpec {
        shard: Shard::WHOLE,
        ..first.spec()?
    };
    let points = grid_points(&first.workspace, whole.stride);
    let jobs = job_list(&whole, &points);
    let position = trial_positions(&whole, &jobs);
    let mut slots: Vec<Option<Trial>> = vec![None; jobs.len()];
    for (dir, m) in dirs.iter().zip(&manifests) {
        let path = dir.join("trials.csv");
        let trials = read_trials(&path, &whole, &points)?;
        let expected = (0..jobs.len()).filter(|k| m.shard.holds(*k)).count();
        if trials.len() != expected {
            bail!(
                "{} has {} trials where shard {} has {expected}: that shard did not finish; re-run it",
                path.display(),
                trials.len(),
                m.shard
            );
        }
        for t in trials {
            let k = *position.get(&key_of(&t)).with_context(|| {
                format!("{}: a trial that is not in the run ({t:?})", path.display())
            })?;
            if !m.shard.holds(k) {
                bail!(
                    "{}: trial {k} belongs to shard {}, not {}",
                    path.display(),
                    k % count + 1,
                    m.shard
                );
            }
            if slots[k].is_some() {
                bail!("{}: trial {k} is listed twice", path.display());
            }
            slots[k] = Some(t);
        }
    }
    // Each shard had its slice's count, each trial in its slice once: all are filled.
    let trials: Vec<Trial> = slots
        .into_iter()
        .collect::<Option<_>>()
        .context("a trial of the run is in no shard")?;
    let manifest = Manifest {
        shard: Shard::WHOLE,
        merged_from: dirs.to_vec(),
        ..first.clone()
    };
    Ok(Merged {
        results: Results {
            spec: whole,
            settings: first.settings.clone(),
            parts: Vec::new(),
            trials,
            wall_s: 0.0,
        },
        workspace: first.workspace.clone(),
        manifest,
    })
}

/// The shards `dirs` (with their `manifests`) are every shard of one run, each once, and
/// none a merge itself.
fn check_shards(dirs: &[PathBuf], manifests: &[Manifest]) -> anyhow::Result<()> {
    let first = &manifests[0];
    for (dir, m) in dirs.iter().zip(manifests).skip(1) {
        for ((name, a), (_, b)) in first.run_identity().into_iter().zip(m.run_identity()) {
            if a != b {
                bail!(
                    "{} and {} are not shards of one run: their {name} differs ({a} vs {b})",
                    dirs[0].display(),
                    dir.display()
                );
            }
        }
    }
    let count = first.shard.count;
    let mut by_index: Vec<Option<&Path>> = vec![None; count];
    for (dir, m) in dirs.iter().zip(manifests) {
        if !m.merged_from.is_empty() {
            bail!(
                "{} is already a merge; name the shards' own folders",
                dir.display()
            );
        }
        let slot = &mut by_index[m.shard.index - 1];
        if let Some(other) = slot {
            bail!(
                "shard {} is given twice ({} and {}): name each shard's folder once",
                m.shard,
                other.display(),
                dir.display()
            );
        }
        *slot = Some(dir);
    }
    let missing: Vec<String> = (1..=count)
        .filter(|i| by_index[i - 1].is_none())
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        bail!(
            "shard(s) {} missing: the merge needs all {count} shards of the run",
            missing.join(", ")
        );
    }

    Ok(())
}

/// Where each trial of the whole run `whole` (its `jobs`) stands in the run, by its key.
fn trial_positions(whole: &ExperimentSpec, jobs: &[Job]) -> HashMap<TrialKey, usize> {
    let keys = setting_keys(whole);
    jobs.iter()
        .enumerate()
        .map(|(k, job)| {
            let (object, value) = &keys[job.setting];
            let pin_sweep_planar =
                whole.parameter == Parameter::PinLength && job.support == SupportMode::Planar;
            let value = if pin_sweep_planar { None } else { *value };
            let key = (
                object.clone(),
                value.map(f64::to_bits),
                job.support.name(),
                job.point.ix,
                job.point.iy,
                job.index,
            );
            (key, k)
        })
        .collect()
}
