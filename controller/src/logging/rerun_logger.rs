//! The executor's logger thread: `JointState` samples in, rerun entities out.
//!
//! Entities (world frame = the cell's; the arm's base transform sits on `world/<arm>`):
//! - `world/<arm>/robot/<link>`: each link's pose from the URDF, its shapes as children;
//! - `world/<arm>/gripper`: the flange pose, the 2F-85 boxes at the measured opening;
//! - `world/<arm>/gripper/weld`: while the hand holds the part, a bar between the pads'
//!   centres (the grasp weld of the physics world), cleared when it lets go;
//! - `world/parts/<arm>`: the part's pose as the driver measures it (physics: where the
//!   world put it; the planner logs its mesh there);
//! - `series/<arm>/…`: joints measured and commanded, jaw opening, the part's speed (from
//!   its measured poses: how a released part settles), loop period and jitter, logger
//!   drops;
//! - `log/<arm>`: mode, plan and grip transitions as text.
//!
//! Everything is on the `executor_time` timeline (the executor's clock).

use std::thread::JoinHandle;

use cell_ipc::{ExecutorMode, FailureReason, JointState, Pose};
use cell_recording::{FLUSH_TIMEOUT, transform};
use cell_robot::{GripperModel, Primitive, RobotModel};
use nalgebra::Isometry3;
use rerun::{EntityPath, RecordingStream};

use super::tap::{LogSamples, LoggerReport};

/// The executor's clock in the recording.
pub const EXECUTOR_TIMELINE: &str = "executor_time";

/// What the logger draws for one arm.
pub struct ArmScene {
    pub arm: String,
    pub robot: RobotModel,
    pub gripper: GripperModel,
    pub base: Isometry3<f64>,
}

const LINK_COLOR: [u8; 4] = [230, 120, 30, 255];
const GRIPPER_COLOR: [u8; 4] = [70, 70, 80, 255];
const WELD_COLOR: [u8; 4] = [240, 200, 40, 255];
/// Palm, finger +y, finger -y, pad +y, pad -y, as `GripperModel::boxes` orders them.
const PADS: [usize; 2] = [3, 4];

/// Starts the logger thread; it ends when the control thread drops its [`super::LogTap`].
pub fn spawn(
    stream: RecordingStream,
    scene: ArmScene,
    samples: LogSamples,
) -> std::io::Result<JoinHandle<LoggerReport>> {
    std::thread::Builder::new()
        .name(format!("logger-{}", scene.arm))
        .spawn(move || {
            let mut report = LoggerReport::default();
            let mut logger = Logger::new(stream, scene);
            if let Err(e) = logger.log_static() {
                eprintln!("executor: warning: logging stopped: {e}");
                report.failed = true;
                return report;
            }
            while let Some(sample) = samples.next() {
                if let Err(e) = logger.log_sample(&sample) {
                    eprintln!("executor: warning: logging stopped: {e}");
                    report.failed = true;
                    break;
                }
                report.samples += 1;
            }
            if let Err(e) = logger.stream.flush_with_timeout(FLUSH_TIMEOUT) {
                eprintln!("executor: warning: the recording was not flushed: {e}");
                report.failed = true;
            }
            report
        })
}

struct Logger {
    stream: RecordingStream,
    scene: ArmScene,
    previous: Option<JointState>,
    /// The last plan announced as executing (the active plan reads 0 between segments).
    announced_plan: u64,
    links: Vec<EntityPath>,
    paths: Paths,
}

/// The per-sample entities, parsed once.
struct Paths {
    gripper: EntityPath,
    weld: EntityPath,
    part: EntityPath,
    part_speed: EntityPath,
    measured: EntityPath,
    commanded: EntityPath,
    width: EntityPath,
    loop_ms: EntityPath,
    dropped: EntityPath,
    speed: EntityPath,
}

type LogResult = Result<(), rerun::RecordingStreamError>;

impl Logger {
    fn new(stream: RecordingStream, scene: ArmScene) -> Self {
        let links = scene
            .robot
            .links
            .iter()
            .map(|l| EntityPath::from(format!("world/{}/robot/{}", scene.arm, l.name)))
            .collect();
        let arm = &scene.arm;
        let series = |name: &str| EntityPath::from(format!("series/{arm}/{name}"));
        let paths = Paths {
            gripper: EntityPath::from(format!("world/{arm}/gripper")),
            weld: EntityPath::from(format!("world/{arm}/gripper/weld")),
            part: EntityPath::from(format!("world/parts/{arm}")),
            part_speed: series("part_speed_mm_s"),
            measured: series("joints_measured_rad"),
            commanded: series("joints_commanded_rad"),
            width: series("gripper_width_m"),
            loop_ms: series("loop_ms"),
            dropped: series("log_dropped"),
            speed: series("speed_percent"),
        };
        Self {
            stream,
            scene,
            previous: None,
            announced_plan: 0,
            links,
            paths,
        }
    }

    fn arm(&self) -> &str {
        &self.scene.arm
    }

    /// The arm's base and every link's shapes, once.
    fn log_static(&self) -> LogResult {
        let s = &self.stream;
        s.log_static(
            format!("world/{}", self.arm()),
            &transform(&self.scene.base),
        )?;
        for (link, path) in self.scene.robot.links.iter().zip(&self.links) {
            for (j, shape) in link.shapes.iter().enumerate() {
                let entity = format!("{path}/shape_{j}");
                s.log_static(entity.as_str(), &transform(&shape.origin))?;
                match shape.primitive {
                    Primitive::Cuboid { half_extents_m: h } => s.log_static(
                        entity,
                        &rerun::Boxes3D::from_half_sizes([[h.x as f32, h.y as f32, h.z as f32]])
                            .with_colors([LINK_COLOR])
                            .with_fill_mode(rerun::FillMode::Solid),
                    )?,
                    Primitive::Cylinder {
                        radius_m,
                        half_length_m,
                    } => s.log_static(
                        entity,
                        &rerun::Cylinders3D::from_lengths_and_radii(
                            [2.0 * half_length_m as f32],
                            [radius_m as f32],
                        )
                        .with_colors([LINK_COLOR])
                        .with_fill_mode(rerun::FillMode::Solid),
                    )?,
                    Primitive::Sphere { radius_m } => s.log_static(
                        entity,
                        &rerun::Ellipsoids3D::from_radii([radius_m as f32])
                            .with_colors([LINK_COLOR])
                            .with_fill_mode(rerun::FillMode::Solid),
                    )?,
                }
            }
        }
        let arm = self.arm();
        let joints: Vec<String> = (1..=6).map(|j| format!("J{j}")).collect();
        for which in ["measured", "commanded"] {
            s.log_static(
                format!("series/{arm}/joints_{which}_rad"),
                &rerun::SeriesLines::new()
                    .with_names(joints.iter().map(|j| format!("{j} {which}"))),
            )?;
        }
        s.log_static(
            format!("series/{arm}/loop_ms"),
            &rerun::SeriesLines::new().with_names(["period", "max jitter"]),
        )?;
        s.log_static(
            format!("series/{arm}/speed_percent"),
            &rerun::SeriesLines::new().with_names(["speed override", "trajectory clock"]),
        )?;
        Ok(())
    }

    fn log_sample(&mut self, state: &JointState) -> LogResult {
        let s = &self.stream;
        let p = &self.paths;
        s.set_duration_secs(EXECUTOR_TIMELINE, state.time_s);
        let poses = self.scene.robot.forward(&state.positions_rad);
        for (path, pose) in self.links.iter().zip(&poses.0) {
            s.log(path.clone(), &transform(pose))?;
        }
        let flange = poses.get(self.scene.robot.flange_link());
        s.log(p.gripper.clone(), &transform(flange))?;
        let boxes = self.scene.gripper.boxes(state.gripper_width_m);
        s.log(
            p.gripper.clone(),
            &rerun::Boxes3D::from_centers_and_half_sizes(
                boxes
                    .iter()
                    .map(|b| <[f32; 3]>::from(b.center_m.cast::<f32>())),
                boxes
                    .iter()
                    .map(|b| <[f32; 3]>::from(b.half_extents_m.cast::<f32>())),
            )
            .with_colors([GRIPPER_COLOR])
            .with_fill_mode(rerun::FillMode::Solid),
        )?;
        if self
            .previous
            .is_none_or(|prev| prev.part_attached != state.part_attached)
        {
            if state.part_attached == 1 {
                let centre = |k: usize| <[f32; 3]>::from(boxes[k].center_m.cast::<f32>());
                s.log(
                    p.weld.clone(),
                    &rerun::LineStrips3D::new([[centre(PADS[0]), centre(PADS[1])]])
                        .with_radii([0.002])
                        .with_colors([WELD_COLOR]),
                )?;
            } else {
                s.log(p.weld.clone(), &rerun::Clear::flat())?;
            }
        }
        if state.part_pose != Pose::IDENTITY {
            s.log(p.part.clone(), &transform(&state.part_pose.to_isometry()))?;
            if let Some(prev) = self
                .previous
                .filter(|prev| prev.part_pose != Pose::IDENTITY && state.time_s > prev.time_s)
            {
                let moved = (state.part_pose.to_isometry().translation.vector
                    - prev.part_pose.to_isometry().translation.vector)
                    .norm();
                s.log(
                    p.part_speed.clone(),
                    &rerun::Scalars::single(moved * 1e3 / (state.time_s - prev.time_s)),
                )?;
            }
        }
        s.log(
            p.measured.clone(),
            &rerun::Scalars::new(state.positions_rad),
        )?;
        s.log(
            p.commanded.clone(),
            &rerun::Scalars::new(state.commanded_positions_rad),
        )?;
        s.log(
            p.width.clone(),
            &rerun::Scalars::single(state.gripper_width_m),
        )?;
        let t = &state.timing;
        s.log(
            p.loop_ms.clone(),
            &rerun::Scalars::new([t.last_period_s * 1e3, t.max_jitter_s * 1e3]),
        )?;
        s.log(
            p.dropped.clone(),
            &rerun::Scalars::single(t.log_dropped as f64),
        )?;
        s.log(
            p.speed.clone(),
            &rerun::Scalars::new([state.speed_fraction * 100.0, state.time_scale * 100.0]),
        )?;
        self.log_transitions(state)?;
        self.previous = Some(*state);
        Ok(())
    }

    fn log_transitions(&mut self, state: &JointState) -> LogResult {
        let mode = |code| ExecutorMode::try_from(code).map_or("unknown", |m| m.name());
        let mut lines = Vec::new();
        let previous = self.previous;
        if previous.is_none_or(|p| p.mode != state.mode) {
            let from = previous.map_or("start", |p| mode(p.mode));
            lines.push(format!("mode {from} → {}", mode(state.mode)));
        }
        if state.active_plan_id != 0 && state.active_plan_id != self.announced_plan {
            self.announced_plan = state.active_plan_id;
            lines.push(format!("executing plan {}", state.active_plan_id));
        }
        if let Some(p) = previous {
            if p.last_completed_plan_id != state.last_completed_plan_id {
                lines.push(format!("plan {} done", state.last_completed_plan_id));
            }
            if p.part_attached != state.part_attached {
                lines.push(if state.part_attached == 1 {
                    "part gripped".to_string()
                } else {
                    "part released".to_string()
                });
            }
            if p.last_abort != state.last_abort && state.last_abort != FailureReason::None.code() {
                let why = FailureReason::try_from(state.last_abort).map_or("unknown", |r| r.name());
                lines.push(format!("aborted: {why}"));
            }
        }
        let level = if ExecutorMode::try_from(state.mode) == Ok(ExecutorMode::Fault) {
            rerun::TextLogLevel::ERROR
        } else {
            rerun::TextLogLevel::INFO
        };
        for line in lines {
            self.stream.log(
                format!("log/{}", self.arm()),
                &rerun::TextLog::new(line).with_level(level),
            )?;
        }
        Ok(())
    }
}
