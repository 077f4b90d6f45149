//! The files of an experiment run: three CSV tables and the PNG plots.
//!
//! - `trials.csv`: one row per trial (request, outcome, graph size, times).
//! - `summary.csv`: one row per (object, value, support): success rate, failures by reason,
//!   mean regrasps, times, the part's placement and grasp counts, its precompute time.
//! - `grid.csv`: one row per (object, value, support, grid corner): the spatial maps' data.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::plots;
use super::spec::{GridPoint, Parameter, Results, Trial};
use super::summary::{FAILURE_CODES, GridCell, Summary, grid_cells};

fn value_text(value: Option<f64>) -> String {
    value.map(|v| v.to_string()).unwrap_or_default()
}

fn optional(value: Option<f64>) -> String {
    value.map(|v| format!("{v:.4}")).unwrap_or_default()
}

fn writer(path: &Path) -> anyhow::Result<csv::Writer<fs::File>> {
    csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))
}

/// The columns naming a row's setting and grid corner, first in `trials.csv` and
/// `grid.csv`.
const CORNER_COLUMNS: [&str; 8] = [
    "object",
    "parameter",
    "value",
    "support",
    "ix",
    "iy",
    "x_m",
    "y_m",
];

/// The columns of `trials.csv` after the corner's, in order.
pub(super) const TRIAL_COLUMNS: [&str; 15] = [
    "trial",
    "start_placement",
    "start_yaw_rad",
    "goal_placement",
    "goal_yaw_rad",
    "success",
    "reason",
    "regrasps",
    "graph_nodes",
    "graph_edges",
    "searches",
    "removed_edges",
    "moments_checked",
    "build_ms",
    "search_ms",
];

fn header(first: &[&str], rest: &[&str]) -> Vec<String> {
    first.iter().chain(rest).map(|s| s.to_string()).collect()
}

fn corner_values(
    object: &str,
    parameter: Parameter,
    value: Option<f64>,
    support: crate::plan::SupportMode,
    point: &GridPoint,
) -> Vec<String> {
    vec![
        object.to_string(),
        parameter.name().to_string(),
        value_text(value),
        support.name().to_string(),
        point.ix.to_string(),
        point.iy.to_string(),
        format!("{:.3}", point.x_m),
        format!("{:.3}", point.y_m),
    ]
}

/// `trials.csv`.
pub fn write_trials(path: &Path, trials: &[Trial]) -> anyhow::Result<()> {
    let mut w = writer(path)?;
    w.write_record(header(&CORNER_COLUMNS, &TRIAL_COLUMNS))?;
    for t in trials {
        let mut row = corner_values(&t.object, t.parameter, t.value, t.support, &t.point);
        row.extend([
            t.index.to_string(),
            t.start.placement.to_string(),
            format!("{:.6}", t.start.yaw_rad),
            t.goal.placement.to_string(),
            format!("{:.6}", t.goal.yaw_rad),
            t.success.to_string(),
            t.reason.unwrap_or_default().to_string(),
            t.regrasps.map(|r| r.to_string()).unwrap_or_default(),
            t.graph_nodes.to_string(),
            t.graph_edges.to_string(),
            t.searches.to_string(),
            t.removed_edges.to_string(),
            t.moments_checked.to_string(),
            format!("{:.4}", t.build_ms),
            format!("{:.4}", t.search_ms),
        ]);
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}

/// `summary.csv`, with the part's figures from `results.settings`.
pub fn write_summary(path: &Path, results: &Results, rows: &[Summary]) -> anyhow::Result<()> {
    let mut w = writer(path)?;
    let mut header = vec![
        "object",
        "parameter",
        "value",
        "support",
        "planar_placements",
        "pin_placements",
        "grasps",
        "precompute_ms",
        "trials",
        "successes",
        "success_rate",
    ];
    header.extend(FAILURE_CODES);
    header.extend([
        "mean_regrasps",
        "mean_graph_nodes",
        "mean_graph_edges",
        "mean_build_ms",
        "mean_search_ms",
        "p95_plan_ms",
    ]);
    w.write_record(&header)?;
    for s in rows {
        // A planar row of a pin sweep has no value; its part is the object's first setting.
        let setting = results
            .settings
            .iter()
            .find(|x| x.object == s.object && (s.value.is_none() || x.value == s.value))
            .context("a summary row without its setting")?;
        let mut row = vec![
            s.object.clone(),
            results.spec.parameter.name().to_string(),
            value_text(s.value),
            s.support.name().to_string(),
            setting.planar_placements.to_string(),
            // Planar rows of a pin sweep stand for no pin length.
            if results.spec.parameter == Parameter::PinLength && s.value.is_none() {
                String::new()
            } else {
                setting.pin_placements.to_string()
            },
            setting.grasps.to_string(),
            format!("{:.2}", setting.precompute_ms),
            s.trials.to_string(),
            s.successes.to_string(),
            format!("{:.4}", s.success_rate()),
        ];
        row.extend(s.failures.iter().map(|(_, n)| n.to_string()));
        row.extend([
            optional(s.mean_regrasps),
            format!("{:.1}", s.mean_nodes),
            format!("{:.1}", s.mean_edges),
            format!("{:.4}", s.mean_build_ms),
            format!("{:.4}", s.mean_search_ms),
            format!("{:.4}", s.p95_plan_ms),
        ]);
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}

/// `grid.csv`.
pub fn write_grid(path: &Path, parameter: Parameter, cells: &[GridCell]) -> anyhow::Result<()> {
    let mut w = writer(path)?;
    w.write_record(header(
        &CORNER_COLUMNS,
        &["trials", "successes", "success_rate", "mean_regrasps"],
    ))?;
    for c in cells {
        let mut row = corner_values(&c.object, parameter, c.value, c.support, &c.point);
        row.extend([
            c.trials.to_string(),
            c.successes.to_string(),
            format!("{:.4}", c.successes as f64 / c.trials.max(1) as f64),
            optional(c.mean_regrasps),
        ]);
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}

/// Writes the tables (and, with `plots`, the PNGs) into `dir`; returns the files written.
/// `summary` is [`summarize`] of the results' trials.
pub fn write_all(
    dir: &Path,
    results: &Results,
    summary: &[Summary],
    workspace: &cell_config::WorkspaceConfig,
    with_plots: bool,
) -> anyhow::Result<Vec<PathBuf>> {
    fs::create_dir_all(dir).with_context(|| {
        format!(
            "creating the output folder {} (choose another with --out)",
            dir.display()
        )
    })?;
    let cells = grid_cells(&results.trials);
    let mut files = vec![
        dir.join("trials.csv"),
        dir.join("summary.csv"),
        dir.join("grid.csv"),
    ];
    write_trials(&files[0], &results.trials)?;
    write_summary(&files[1], results, summary)?;
    write_grid(&files[2], results.spec.parameter, &cells)?;
    if with_plots {
        files.extend(plots::draw_all(dir, results, summary, &cells, workspace)?);
    }
    Ok(files)
}

/// The summary rows as a text table for the terminal.
pub fn summary_table(parameter: Parameter, rows: &[Summary]) -> String {
    let mut out = String::new();
    let value_head = if parameter == Parameter::None {
        String::new()
    } else {
        format!("{:>10} ", parameter.name())
    };
    out.push_str(&format!(
        "{:<8} {value_head}{:<7} {:>7} {:>8} {:>9} {:>10} {:>10}\n",
        "object", "support", "trials", "success", "regrasps", "build ms", "search ms"
    ));
    for s in rows {
        let value = match (parameter, s.value) {
            (Parameter::None, _) => String::new(),
            (_, Some(v)) => format!("{v:>10} "),
            (_, None) => format!("{:>10} ", "-"),
        };
        out.push_str(&format!(
            "{:<8} {value}{:<7} {:>7} {:>7.1}% {:>9} {:>10.3} {:>10.3}\n",
            s.object,
            s.support.name(),
            s.trials,
            100.0 * s.success_rate(),
            s.mean_regrasps
                .map(|r| format!("{r:.2}"))
                .unwrap_or_else(|| "-".into()),
            s.mean_build_ms,
            s.mean_search_ms,
        ));
    }
    out
}
