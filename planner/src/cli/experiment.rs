//! `planner experiment`: the paper's experiments from the command line, with a progress bar.

use std::path::Path;

use anyhow::{Context, bail};
use cell_config::CellConfig;
use cell_robot::RobotModel;
use indicatif::{ProgressBar, ProgressStyle};

use crate::experiment::{self, ExperimentSpec, Parameter, Progress, Shard};
use crate::object::catalogue;
use crate::plan::SupportMode;

/// The sweep of `planner experiment --sweep`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SweepArg {
    PinLength,
    Density,
    Scale,
}

impl From<Option<SweepArg>> for Parameter {
    fn from(value: Option<SweepArg>) -> Self {
        match value {
            None => Parameter::None,
            Some(SweepArg::PinLength) => Parameter::PinLength,
            Some(SweepArg::Density) => Parameter::GraspDensity,
            Some(SweepArg::Scale) => Parameter::Scale,
        }
    }
}

/// Options of `planner experiment`, as typed.
pub struct ExperimentCommand<'a> {
    pub objects: &'a str,
    pub supports: &'a str,
    pub trials: Option<usize>,
    pub seed: u64,
    pub stride: usize,
    pub sweep: Option<SweepArg>,
    pub values: Option<&'a str>,
    pub out: &'a Path,
    pub jobs: Option<usize>,
    pub plots: bool,
    pub progress: bool,
    pub shard: Shard,
}

fn list(text: &str) -> impl Iterator<Item = &str> {
    text.split(',').map(str::trim).filter(|s| !s.is_empty())
}

/// `--objects`: "all" or a comma list of built-in names and mesh paths.
pub fn parse_objects(text: &str) -> Vec<String> {
    if text.trim() == "all" {
        return catalogue::NAMES.iter().map(|s| s.to_string()).collect();
    }
    list(text).map(str::to_string).collect()
}

/// `--supports`: a comma list of planar, pin and mixed.
pub fn parse_supports(text: &str) -> anyhow::Result<Vec<SupportMode>> {
    list(text)
        .map(|s| match s {
            "planar" => Ok(SupportMode::Planar),
            "pin" => Ok(SupportMode::Pin),
            "mixed" => Ok(SupportMode::Mixed),
            other => bail!("--supports: `{other}` is not a support; use planar, pin or mixed"),
        })
        .collect()
}

/// `--values`: a comma list of numbers.
pub fn parse_values(text: &str) -> anyhow::Result<Vec<f64>> {
    list(text)
        .map(|s| {
            s.parse::<f64>()
                .with_context(|| format!("--values: `{s}` is not a number"))
        })
        .collect()
}

struct Bar(ProgressBar);

impl Progress for Bar {
    fn start(&self, trials: u64) {
        self.0.set_length(trials);
    }

    fn advance(&self) {
        self.0.inc(1);
    }
}

/// Runs the experiment and writes its files; returns the text to print.
pub fn run_experiment(
    config: &CellConfig,
    robot: RobotModel,
    command: &ExperimentCommand,
) -> anyhow::Result<String> {
    let parameter = Parameter::from(command.sweep);
    let values = match (command.values, parameter) {
        (Some(_), Parameter::None) => bail!("--values needs --sweep pin-length|density|scale"),
        (Some(text), _) => parse_values(text)?,
        (None, p) => p.default_values(),
    };
    let spec = ExperimentSpec {
        objects: parse_objects(command.objects),
        supports: parse_supports(command.supports)?,
        trials_per_point: command
            .trials
            .unwrap_or(config.workspace.trials_per_point as usize),
        seed: command.seed,
        stride: command.stride,
        parameter,
        values,
        shard: command.shard,
    };
    let bar = if command.progress {
        ProgressBar::new(0)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} trials, {eta} left")
            .expect("a valid progress template")
            .progress_chars("=> "),
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(command.jobs.unwrap_or(0))
        .build()
        .context("starting the worker threads")?;
    let progress = Bar(bar);
    let results = pool.install(|| experiment::run(config, robot, &spec, &progress))?;
    progress.0.finish_and_clear();
    let summary = experiment::summarize(&results.trials);
    let mut files = experiment::output::write_all(
        command.out,
        &results,
        &summary,
        &config.workspace,
        command.plots,
    )?;
    files.push(experiment::shard::write_manifest(
        command.out,
        &results,
        config,
    )?);
    let mut text = experiment::output::summary_table(spec.parameter, &summary);
    let threads = pool.current_num_threads();
    let shard = if spec.shard == Shard::WHOLE {
        String::new()
    } else {
        format!(
            ", shard {} (merge all {} with `planner experiment merge`)",
            spec.shard, spec.shard.count
        )
    };
    text.push_str(&format!(
        "\n{} trials in {:.1} s on {threads} thread{} (seed {}{shard}); wrote:\n",
        results.trials.len(),
        results.wall_s,
        if threads == 1 { "" } else { "s" },
        spec.seed
    ));
    push_files(&mut text, &files);
    Ok(text.trim_end().to_string())
}

fn push_files(text: &mut String, files: &[std::path::PathBuf]) {
    for f in files {
        text.push_str(&format!("  {}\n", f.display()));
    }
}

/// `planner experiment merge`: joins shards' folders into `out` as one run writes it;
/// returns the text to print.
pub fn merge_experiment(
    dirs: &[std::path::PathBuf],
    out: &Path,
    plots: bool,
) -> anyhow::Result<String> {
    if let Some(dir) = dirs.iter().find(|d| d.as_path() == out) {
        bail!(
            "--out {} is one of the shards: merge into a folder of its own",
            dir.display()
        );
    }
    let merged = experiment::shard::merge(dirs)?;
    let summary = experiment::summarize(&merged.results.trials);
    let mut files =
        experiment::output::write_all(out, &merged.results, &summary, &merged.workspace, plots)?;
    files.push(merged.write_manifest(out)?);
    let mut text = experiment::output::summary_table(merged.results.spec.parameter, &summary);
    text.push_str(&format!(
        "\n{} trials from {} shards (seed {}); wrote:\n",
        merged.results.trials.len(),
        dirs.len(),
        merged.results.spec.seed
    ));
    push_files(&mut text, &files);
    Ok(text.trim_end().to_string())
}
