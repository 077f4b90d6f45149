//! PNG charts like the paper's figures (plotters, bitmap backend, an embedded font so the
//! labels do not depend on the machine's fonts).
//!
//! - `success_rate.png`, `regrasp_length.png`: one bar per object and support (planar blue,
//!   pin red, mixed green), as the paper's Fig. 9 and 14.
//! - `map_<object>.png`: success rate and mean length at every grid corner, one column per
//!   support, the robot at the top (north), its left (+y) to the right (paper Fig. 15–17).
//! - `sweep_<parameter>_{success,build_ms,search_ms}.png`: one panel per object, one line per
//!   support against the swept value (paper Fig. 10–13).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{Context, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::spec::{ExperimentSpec, Parameter, Results};
use super::summary::{GridCell, Summary};
use crate::plan::SupportMode;

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// Registers the embedded font once; every call reports whether that worked.
fn register_font() -> anyhow::Result<()> {
    static LOADED: OnceLock<bool> = OnceLock::new();
    let loaded = *LOADED
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    anyhow::ensure!(loaded, "the embedded plot font does not load");
    Ok(())
}

fn support_color(support: SupportMode) -> RGBColor {
    match support {
        SupportMode::Planar => RGBColor(40, 90, 200),
        SupportMode::Pin => RGBColor(210, 45, 45),
        SupportMode::Mixed => RGBColor(40, 150, 70),
    }
}

/// Red (0) through yellow to green (1).
fn ramp(t: f64) -> RGBColor {
    let stops = [
        (215.0, 48.0, 39.0),
        (254.0, 224.0, 100.0),
        (26.0, 152.0, 80.0),
    ];
    let t = t.clamp(0.0, 1.0) * 2.0;
    let (a, b, f) = if t < 1.0 {
        (stops[0], stops[1], t)
    } else {
        (stops[1], stops[2], t - 1.0)
    };
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// One figure of a summary row, `None` where it has none.
type Metric = fn(&Summary) -> Option<f64>;

fn plot_error<E: std::fmt::Debug>(file: &Path) -> impl FnOnce(E) -> anyhow::Error + '_ {
    move |e| anyhow!("drawing {}: {e:?}", file.display())
}

fn draw_png(
    file: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> Result<(), Box<dyn std::error::Error>>,
) -> anyhow::Result<()> {
    let root = BitMapBackend::new(file, size).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error(file))?;
    draw(&root).map_err(|e| anyhow!("drawing {}: {e}", file.display()))?;
    root.present().map_err(plot_error(file))?;
    Ok(())
}

/// Every plot that fits `results`; returns the files written.
pub fn draw_all(
    dir: &Path,
    results: &Results,
    summary: &[Summary],
    cells: &[GridCell],
    workspace: &cell_config::WorkspaceConfig,
) -> anyhow::Result<Vec<PathBuf>> {
    register_font()?;
    let mut files = Vec::new();
    let spec = &results.spec;
    if spec.parameter == Parameter::None {
        let file = dir.join("success_rate.png");
        bars(&file, spec, summary, "success rate (%)", |s| {
            Some(100.0 * s.success_rate())
        })?;
        files.push(file);
        let file = dir.join("regrasp_length.png");
        bars(
            &file,
            spec,
            summary,
            "mean intermediate placements (successful trials)",
            |s| s.mean_regrasps,
        )?;
        files.push(file);
        for object in &spec.objects {
            let file = dir.join(format!("map_{}.png", file_stem(object)));
            map(&file, object, spec, cells, workspace)?;
            files.push(file);
        }
    } else {
        let metrics: [(&str, &str, Metric); 3] = [
            ("success", "success rate (%)", |s| {
                Some(100.0 * s.success_rate())
            }),
            ("build_ms", "mean graph build time (ms)", |s| {
                Some(s.mean_build_ms)
            }),
            ("search_ms", "mean search time (ms)", |s| {
                Some(s.mean_search_ms)
            }),
        ];
        for (suffix, label, metric) in metrics {
            let file = dir.join(format!("sweep_{}_{suffix}.png", spec.parameter.name()));
            sweep(&file, spec, summary, label, metric)?;
            files.push(file);
        }
    }
    Ok(files)
}

/// A tick label: whole numbers without decimals, others with at most three.
fn tick(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else {
        let text = format!("{v:.3}");
        text.trim_end_matches('0').to_string()
    }
}

/// An object name usable in a file name (mesh paths become their stem).
pub(super) fn file_stem(object: &str) -> String {
    let stem = Path::new(object)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| object.to_string());
    stem.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn bars(
    file: &Path,
    spec: &ExperimentSpec,
    summary: &[Summary],
    label: &str,
    metric: impl Fn(&Summary) -> Option<f64>,
) -> anyhow::Result<()> {
    let objects = &spec.objects;
    let supports = &spec.supports;
    let top = summary
        .iter()
        .filter_map(&metric)
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * 1.15;
    draw_png(file, (1200, 600), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(label, (FAMILY, 26))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..objects.len() as f64, 0.0..top)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .max_light_lines(0)
            .x_labels(objects.len() * 2 + 1)
            .x_label_formatter(&|x| {
                let k = x.floor() as usize;
                if (x - k as f64 - 0.5).abs() < 0.26 && k < objects.len() {
                    file_stem(&objects[k])
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&tick)
            .y_desc(label)
            .label_style((FAMILY, 16))
            .draw()?;
        let width = 0.8 / supports.len() as f64;
        for (k, object) in objects.iter().enumerate() {
            for (j, &support) in supports.iter().enumerate() {
                let Some(s) = summary
                    .iter()
                    .find(|s| &s.object == object && s.support == support)
                else {
                    continue;
                };
                let Some(v) = metric(s) else { continue };
                let x0 = k as f64 + 0.1 + j as f64 * width;
                let color = support_color(support);
                chart.draw_series([Rectangle::new(
                    [(x0, 0.0), (x0 + width * 0.92, v)],
                    color.filled(),
                )])?;
                chart.draw_series([Text::new(
                    format!("{v:.1}"),
                    (x0, v + top * 0.01),
                    (FAMILY, 13).into_font(),
                )])?;
            }
        }
        // Legend entries only: empty rectangles carry the labels.
        for &support in supports {
            let color = support_color(support);
            chart
                .draw_series([Rectangle::new([(0.0, 0.0), (0.0, 0.0)], color.filled())])?
                .label(support.name())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 14, y + 6)], color.filled())
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font((FAMILY, 16))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        Ok(())
    })
}

fn map(
    file: &Path,
    object: &str,
    spec: &ExperimentSpec,
    cells: &[GridCell],
    workspace: &cell_config::WorkspaceConfig,
) -> anyhow::Result<()> {
    let supports = &spec.supports;
    let [x0, x1] = workspace.x_range_m;
    let [y0, y1] = workspace.y_range_m;
    let half = workspace.cell_size_m * spec.stride as f64 / 2.0;
    let longest = cells
        .iter()
        .filter(|c| c.object == object)
        .filter_map(|c| c.mean_regrasps)
        .fold(1.0f64, f64::max);
    let (w, h) = (460 * supports.len() as u32, 900);
    draw_png(file, (w, h), |root| {
        let root = root.titled(
            &format!(
                "{}: success rate and regrasp length over the workspace",
                file_stem(object)
            ),
            (FAMILY, 22),
        )?;
        let panels = root.split_evenly((2, supports.len()));
        for (row, what) in ["success", "length"].into_iter().enumerate() {
            for (col, &support) in supports.iter().enumerate() {
                let area = &panels[row * supports.len() + col];
                let mine: Vec<&GridCell> = cells
                    .iter()
                    .filter(|c| c.object == object && c.support == support)
                    .collect();
                let trials: usize = mine.iter().map(|c| c.trials).sum();
                let successes: usize = mine.iter().map(|c| c.successes).sum();
                let caption = if what == "success" {
                    format!(
                        "{}: success {:.1}% (red 0, green 1)",
                        support.name(),
                        100.0 * successes as f64 / trials.max(1) as f64
                    )
                } else {
                    format!(
                        "{}: mean regrasps (green 0, red {longest:.1}; grey: none)",
                        support.name()
                    )
                };
                let mut chart = ChartBuilder::on(area)
                    .caption(caption, (FAMILY, 15))
                    .margin(10)
                    .x_label_area_size(30)
                    .y_label_area_size(45)
                    .build_cartesian_2d((y0 - half)..(y1 + half), (x1 + half)..(x0 - half))?;
                chart
                    .configure_mesh()
                    .disable_mesh()
                    .x_desc("y (m)")
                    .y_desc("x (m), robot at the top")
                    .label_style((FAMILY, 12))
                    .draw()?;
                chart.draw_series(mine.iter().map(|c| {
                    let color = if what == "success" {
                        ramp(c.successes as f64 / c.trials.max(1) as f64)
                    } else {
                        c.mean_regrasps
                            .map(|r| ramp(1.0 - r / longest))
                            .unwrap_or(RGBColor(190, 190, 190))
                    };
                    let (x, y) = (c.point.x_m, c.point.y_m);
                    Rectangle::new([(y - half, x - half), (y + half, x + half)], color.filled())
                }))?;
            }
        }
        Ok(())
    })
}

fn sweep(
    file: &Path,
    spec: &ExperimentSpec,
    summary: &[Summary],
    label: &str,
    metric: Metric,
) -> anyhow::Result<()> {
    let parameter = spec.parameter;
    let xs: Vec<f64> = spec.values.iter().map(|&v| parameter.display(v)).collect();
    let (lo, hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let pad = ((hi - lo) * 0.05).max(0.5);
    let columns = if spec.objects.len() > 1 { 2 } else { 1 };
    let rows = spec.objects.len().div_ceil(columns);
    draw_png(
        file,
        (560 * columns as u32, 300 * rows as u32 + 40),
        |root| {
            let root = root.titled(label, (FAMILY, 22))?;
            let panels = root.split_evenly((rows, columns));
            for (object, area) in spec.objects.iter().zip(panels.iter()) {
                let mine: Vec<&Summary> = summary.iter().filter(|s| &s.object == object).collect();
                let top = mine
                    .iter()
                    .filter_map(|s| metric(s))
                    .fold(0.0f64, f64::max)
                    .max(1e-6)
                    * 1.1;
                let mut chart = ChartBuilder::on(area)
                    .caption(file_stem(object), (FAMILY, 16))
                    .margin(8)
                    .x_label_area_size(32)
                    .y_label_area_size(50)
                    .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..top)?;
                chart
                    .configure_mesh()
                    // Fine grid lines add nothing to read and triple the file size.
                    .max_light_lines(0)
                    .x_label_formatter(&tick)
                    .y_label_formatter(&tick)
                    .x_desc(parameter.label())
                    .label_style((FAMILY, 12))
                    .draw()?;
                for &support in &spec.supports {
                    let color = support_color(support);
                    let points: Vec<(f64, f64)> = spec
                        .values
                        .iter()
                        .filter_map(|&v| {
                            let s = mine.iter().find(|s| {
                                s.support == support && (s.value == Some(v) || s.value.is_none())
                            })?;
                            Some((parameter.display(v), metric(s)?))
                        })
                        .collect();
                    chart
                        .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))?
                        .label(support.name())
                        .legend(move |(x, y)| {
                            PathElement::new([(x, y), (x + 16, y)], color.stroke_width(2))
                        });
                    chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.9))
                    .border_style(BLACK)
                    .label_font((FAMILY, 12))
                    .position(SeriesLabelPosition::LowerRight)
                    .draw()?;
            }
            Ok(())
        },
    )
    .with_context(|| format!("plotting {label}"))
}
