//! The rerun side of [`super::PlanLog`].
//!
//! Entities:
//! - `world/table`, `world/pin`, `world/workspace`: the fixed scene (static);
//! - `world/parts/<arm>`: the part's mesh and start pose (the executor moves it from there);
//! - `world/plans/<arm>/step_<k>`: the placements of the chosen sequence, where they will
//!   rest, each with the grasp used there drawn as hand segments; `…/tcp_path` the planned
//!   path of the grasp centre;
//! - `graph/<arm>`: the request's regrasp graph, the chosen path in colour;
//! - `log/<arm>`, `log/planner`: events;
//! - `inspect/…` and `graph/object` for `planner inspect`.

use cell_config::CellConfig;
use cell_recording::{FLUSH_TIMEOUT, transform};
use nalgebra::{Isometry3, Point3, Translation3};
use rerun::RecordingStream;

use super::view::{EXECUTOR_TIMELINE, Level, PLAN_TIMELINE, PlanView};
use crate::graph::PartPlan;
use crate::grasp::Grasp;
use crate::object::ObjectModel;
use crate::placement::{Placement, PlacementKind};
use crate::plan::SupportMode;
use style::{CHOSEN, GHOST, GRASP, GRID, HAND_M, PART, PIN, TABLE, node_name, point};

mod graph;
mod style;

pub(super) type LogResult = Result<(), rerun::RecordingStreamError>;

/// Rejected candidates logged per plan, at most (the rest are counted).
const REJECTED_SHOWN: usize = 200;

pub struct Drawer {
    stream: RecordingStream,
    sequence: i64,
    warned: bool,
}

impl Drawer {
    pub fn new(stream: RecordingStream) -> Self {
        Self {
            stream,
            sequence: 0,
            warned: false,
        }
    }

    /// Warns once about a logging error; planning goes on.
    pub fn report(&mut self, result: LogResult) {
        if let Err(e) = result
            && !self.warned
        {
            self.warned = true;
            eprintln!("planner: warning: logging failed: {e}");
        }
    }

    pub fn flush(&mut self) {
        let result = self.stream.flush_with_timeout(FLUSH_TIMEOUT);
        if let Err(e) = result {
            eprintln!("planner: warning: the recording was not flushed: {e}");
        }
    }

    pub fn scene(&self, config: &CellConfig) -> LogResult {
        let s = &self.stream;
        let t = &config.table;
        let [x0, x1] = t.x_range_m;
        let [y0, y1] = t.y_range_m;
        s.log_static(
            "world/table",
            &rerun::Boxes3D::from_centers_and_half_sizes(
                [[
                    ((x0 + x1) / 2.0) as f32,
                    ((y0 + y1) / 2.0) as f32,
                    (t.surface_z_m - t.thickness_m / 2.0) as f32,
                ]],
                [[
                    ((x1 - x0) / 2.0) as f32,
                    ((y1 - y0) / 2.0) as f32,
                    (t.thickness_m / 2.0) as f32,
                ]],
            )
            .with_colors([TABLE])
            .with_fill_mode(rerun::FillMode::Solid),
        )?;
        let p = &config.pin;
        s.log_static(
            "world/pin",
            &rerun::Cylinders3D::from_lengths_and_radii([p.length_m as f32], [p.radius_m as f32])
                .with_centers([[
                    p.position_m[0] as f32,
                    p.position_m[1] as f32,
                    (t.surface_z_m + p.length_m / 2.0) as f32,
                ]])
                .with_colors([PIN])
                .with_fill_mode(rerun::FillMode::Solid),
        )?;
        let w = &config.workspace;
        let z = (t.surface_z_m + 0.0005) as f32;
        let steps = |range: [f64; 2]| {
            let n = ((range[1] - range[0]) / w.cell_size_m).round() as usize;
            (0..=n).map(move |i| (range[0] + i as f64 * w.cell_size_m) as f32)
        };
        let [wx0, wx1] = w.x_range_m.map(|v| v as f32);
        let [wy0, wy1] = w.y_range_m.map(|v| v as f32);
        let mut lines: Vec<[[f32; 3]; 2]> = steps(w.x_range_m)
            .map(|x| [[x, wy0, z], [x, wy1, z]])
            .collect();
        lines.extend(steps(w.y_range_m).map(|y| [[wx0, y, z], [wx1, y, z]]));
        s.log_static(
            "world/workspace",
            &rerun::LineStrips3D::new(lines)
                .with_colors([GRID])
                .with_radii([0.0008]),
        )
    }

    /// Puts what follows at `time_s` on the executor clock, or off that timeline.
    pub fn at(&self, time_s: Option<f64>) {
        match time_s {
            Some(t) => self.stream.set_duration_secs(EXECUTOR_TIMELINE, t),
            None => self.stream.disable_timeline(EXECUTOR_TIMELINE),
        }
    }

    /// The viewer layout for a cell run: the 3D cell and the events on the left, the
    /// regrasp graph and the time series on the right.
    pub fn layout(&self, config: &CellConfig) -> LogResult {
        use rerun::blueprint::{
            Blueprint, BlueprintActivation, ContainerLike, GraphView, Horizontal, Spatial3DView,
            Tabs, TextLogView, TimeSeriesView, Vertical,
        };
        let mut graphs: Vec<ContainerLike> = Vec::new();
        let mut series: Vec<ContainerLike> = Vec::new();
        for arm in config.arms.iter().map(|a| a.name.as_str()) {
            graphs.push(
                GraphView::new(format!("regrasp graph {arm}"))
                    .with_origin(format!("/graph/{arm}"))
                    .into(),
            );
            for (name, entity) in [
                ("joints measured", "joints_measured_rad"),
                ("joints commanded", "joints_commanded_rad"),
                ("jaw opening", "gripper_width_m"),
                ("loop period", "loop_ms"),
                ("logger drops", "log_dropped"),
            ] {
                series.push(
                    TimeSeriesView::new(format!("{arm}: {name}"))
                        .with_origin(format!("/series/{arm}/{entity}"))
                        .into(),
                );
            }
        }
        let left = Vertical::new([
            Spatial3DView::new("cell").with_origin("/world").into(),
            TextLogView::new("events").with_origin("/log").into(),
        ])
        .with_row_shares([3.0, 1.0]);
        let right = Vertical::new([Tabs::new(graphs).into(), Tabs::new(series).into()]);
        Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([3.0, 2.0]))
            .send(&self.stream, BlueprintActivation::default())
    }

    pub fn event(&self, arm: Option<&str>, text: &str, level: Level) -> LogResult {
        let level = match level {
            Level::Info => rerun::TextLogLevel::INFO,
            Level::Warn => rerun::TextLogLevel::WARN,
            Level::Error => rerun::TextLogLevel::ERROR,
        };
        self.stream.log(
            format!("log/{}", arm.unwrap_or("planner")),
            &rerun::TextLog::new(text).with_level(level),
        )
    }

    fn mesh(object: &ObjectModel, color: [u8; 4]) -> rerun::Mesh3D {
        rerun::Mesh3D::new(object.mesh.vertices.iter().map(point))
            .with_triangle_indices(object.mesh.triangles.iter().copied())
            .with_albedo_factor(color)
    }

    /// Grasps as the paper draws them: the jaw line between the contacts and the approach
    /// segment ending at the grasp centre (object frame).
    fn hands<'a>(grasps: impl Iterator<Item = &'a Grasp>, color: [u8; 4]) -> rerun::LineStrips3D {
        let mut strips: Vec<Vec<[f32; 3]>> = Vec::new();
        for g in grasps {
            strips.push(vec![point(&g.contacts[0]), point(&g.contacts[1])]);
            let back = g.center - g.approach * f64::from(HAND_M);
            strips.push(vec![point(&back), point(&g.center)]);
        }
        rerun::LineStrips3D::new(strips)
            .with_colors([color])
            .with_radii([0.0006])
    }

    pub fn plan(&mut self, view: &PlanView<'_>) -> LogResult {
        self.sequence += 1;
        let s = &self.stream;
        s.set_time_sequence(PLAN_TIMELINE, self.sequence);
        self.at(view.executor_time_s);
        let arm = view.arm;
        let part = &view.report.part;
        let part_entity = format!("world/parts/{arm}");
        s.log(part_entity.as_str(), &Self::mesh(&part.object, PART))?;
        if let Some(start) = &view.part_start {
            s.log(part_entity.as_str(), &transform(start))?;
        }
        let plans = format!("world/plans/{arm}");
        s.log(plans.as_str(), &rerun::Clear::recursive())?;
        let text = match (&view.report.plan, view.report.reason()) {
            (Ok(plan), None) => format!(
                "plan {}: {} regrasps, {:.1} ms, {:.2} s of motion{}",
                view.request_id,
                plan.regrasps(),
                view.report.timings.total_ms,
                view.report
                    .motion
                    .as_ref()
                    .and_then(|m| m.as_ref().ok())
                    .map_or(0.0, |m| m.duration_s()),
                cell_ipc::comparison_text(1 + view.runner_up_s.len(), view.runner_up_s)
            ),
            (_, reason) => format!(
                "plan {} failed: {}",
                view.request_id,
                reason.unwrap_or_default()
            ),
        };
        let level = if view.report.success() {
            Level::Info
        } else {
            Level::Warn
        };
        self.event(Some(arm), &text, level)?;
        self.graph(view)?;
        self.rejected(view)?;
        let Ok(plan) = &view.report.plan else {
            return Ok(());
        };
        for (k, node) in plan.path.iter().enumerate() {
            let entity = format!("{plans}/step_{k}");
            s.log(entity.as_str(), &transform(&node.world))?;
            s.log(format!("{entity}/part"), &Self::mesh(&part.object, GHOST))?;
            let used: Vec<&Grasp> = [k.checked_sub(1), Some(k)]
                .into_iter()
                .flatten()
                .filter_map(|t| plan.transfers.get(t))
                .map(|t| &part.grasps[t.grasp])
                .collect();
            s.log(
                format!("{entity}/grasps"),
                &Self::hands(used.into_iter(), CHOSEN),
            )?;
        }
        if let Some(Ok(motion)) = &view.report.motion {
            let tcp = view.cell.gripper.tcp();
            let path: Vec<[f32; 3]> = motion
                .waypoints()
                .iter()
                .map(|w| {
                    let pose = view.cell.base * view.cell.robot.flange(&w.positions) * tcp;
                    point(&Point3::from(pose.translation.vector))
                })
                .collect();
            s.log(
                format!("{plans}/tcp_path"),
                &rerun::LineStrips3D::new([path])
                    .with_colors([CHOSEN])
                    .with_radii([0.001]),
            )?;
        }
        Ok(())
    }

    /// What the request's searches tried and dropped, one text entry each under
    /// `graph/<arm>/rejected` (banned transfers, removed transfers, failed moments), after
    /// a count; at most [`REJECTED_SHOWN`] entries, then how many more.
    fn rejected(&self, view: &PlanView<'_>) -> LogResult {
        let entity = format!("graph/{}/rejected", view.arm);
        let r = &view.report.rejected;
        let summary = format!(
            "plan {}: {} candidates dropped: {} transfers banned after a motion failure, {} transfers without a grasp at both ends, {} grasp moments infeasible, {} first placements from the hand",
            view.request_id,
            r.len(),
            r.banned.len(),
            r.edges.len(),
            r.moments.len(),
            r.from_hand.len()
        );
        self.stream
            .log(entity.as_str(), &rerun::TextLog::new(summary))?;
        let lines = r.lines();
        for line in lines.iter().take(REJECTED_SHOWN) {
            self.stream.log(
                entity.as_str(),
                &rerun::TextLog::new(line.as_str()).with_level(rerun::TextLogLevel::DEBUG),
            )?;
        }
        if lines.len() > REJECTED_SHOWN {
            let more = format!("… and {} more", lines.len() - REJECTED_SHOWN);
            self.stream
                .log(entity.as_str(), &rerun::TextLog::new(more))?;
        }
        Ok(())
    }

    pub fn object(&mut self, part: &PartPlan, support: SupportMode) -> LogResult {
        let s = &self.stream;
        let kinds: &[PlacementKind] = match support {
            SupportMode::Planar => &[PlacementKind::Planar],
            SupportMode::Pin => &[PlacementKind::Pin],
            SupportMode::Mixed => &[PlacementKind::Planar, PlacementKind::Pin],
        };
        let size = part
            .object
            .mesh
            .vertices
            .iter()
            .fold(0.0f64, |m, v| m.max((v - part.object.com).norm()));
        let spacing = (3.0 * size).max(0.1);
        for (row, &kind) in kinds.iter().enumerate() {
            let placements: &[Placement] = match kind {
                PlacementKind::Planar => &part.planar,
                PlacementKind::Pin => &part.pin,
            };
            for (i, p) in placements.iter().enumerate() {
                let entity = format!("inspect/{}", node_name(kind, i));
                let offset = Isometry3::from_parts(
                    Translation3::new(i as f64 * spacing, row as f64 * spacing * 1.5, 0.0),
                    nalgebra::UnitQuaternion::identity(),
                );
                s.log_static(entity.as_str(), &transform(&offset))?;
                s.log_static(format!("{entity}/part"), &transform(&p.pose))?;
                s.log_static(format!("{entity}/part"), &Self::mesh(&part.object, PART))?;
                let grasps = part.grasp_set(kind, i).iter().map(|g| &part.grasps[g]);
                s.log_static(format!("{entity}/part/grasps"), &Self::hands(grasps, GRASP))?;
                let half = (spacing * 0.45) as f32;
                s.log_static(
                    format!("{entity}/table"),
                    &rerun::Boxes3D::from_centers_and_half_sizes(
                        [[0.0, 0.0, -0.001]],
                        [[half, half, 0.001]],
                    )
                    .with_colors([TABLE]),
                )?;
                if let Some((base, tip)) = &p.pin {
                    s.log_static(
                        format!("{entity}/pin"),
                        &rerun::LineStrips3D::new([[point(base), point(tip)]])
                            .with_colors([PIN])
                            .with_radii([part.settings.pin_radius_m as f32]),
                    )?;
                }
                s.log_static(
                    format!("{entity}/label"),
                    &rerun::Points3D::new([[0.0, -half, 0.0]]).with_labels([format!(
                        "{} ({} grasps, margin {:.2})",
                        node_name(kind, i),
                        part.grasp_set(kind, i).len(),
                        p.stability_margin
                    )]),
                )?;
            }
        }
        self.object_graph(part, kinds)
    }
}
