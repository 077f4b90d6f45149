//! The executor's control logic, free of threads and IPC so it can be tested tick by tick.
//!
//! [`Executor::submit`] validates and queues segments; [`Executor::tick`] runs one control
//! period: interpolate the active segment, apply gripper commands as their waypoints pass,
//! watch the path tolerance, and handle stop/hold/resume/reset and stream underrun.
//!
//! Stops along the path use time scaling: the trajectory clock slows to zero, so the arm
//! decelerates on its planned (collision-checked) path. Only an underrun in the middle of
//! a motion, where no path is left, brakes along the last velocity instead.

pub mod control_loop;
pub mod setup;

use std::collections::VecDeque;

use cell_ipc::{
    CommandKind, ExecutorMode, FailureReason, GripperCommand, SEGMENT_SETS_PART_POSE_FLAG,
    TrajectorySegment,
};
use nalgebra::Isometry3;

use crate::driver::{DriverCommand, DriverState, GripperTarget, Joints};
use crate::trajectory::{JointLimits, Rejection, SegmentStart, sample, validate_segment};

/// Settings of the control logic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExecutorSettings {
    pub path_tolerance_rad: f64,
    pub continuity_tolerance_rad: f64,
    /// Braking deceleration per joint (rad/s²).
    pub stop_deceleration_rad_s2: Joints,
    /// How fast the trajectory clock ramps to a stop or back (1/s).
    pub time_scale_rate: f64,
    pub stroke_m: f64,
    /// Most segments queued (accepted, not started).
    pub queue_capacity: usize,
}

struct Active {
    segment: Box<TrajectorySegment>,
    t: f64,
    /// Next waypoint whose gripper command has not been applied.
    next_gripper: usize,
    waypoint: usize,
}

/// What the executor is doing, for the state message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExecutorStatus {
    pub mode: ExecutorMode,
    pub plan_id: u64,
    pub segment: u32,
    pub waypoint: u32,
    pub queued: u32,
    pub last_abort: FailureReason,
    /// Plans that finished their last segment, and the id of the latest.
    pub plans_done: u64,
    pub last_done_plan: u64,
}

/// The control logic of one arm.
pub struct Executor {
    settings: ExecutorSettings,
    limits: JointLimits,
    mode: ExecutorMode,
    queue: VecDeque<Box<TrajectorySegment>>,
    active: Option<Active>,
    /// Segments finished or dropped, handed back for freeing off the control thread.
    spent: VecDeque<Box<TrajectorySegment>>,
    time_scale: f64,
    target_scale: f64,
    /// Drop everything once the clock has stopped (a stop command, not a hold).
    drop_when_stopped: bool,
    command: DriverCommand,
    previous_command: DriverCommand,
    /// (plan, segment) of the last accepted segment of an open plan.
    open_plan: Option<(u64, u32)>,
    last_abort: FailureReason,
    plans_done: u64,
    last_done_plan: u64,
    /// Where the part rests when the next segment starts, for the driver.
    part_to_place: Option<Isometry3<f64>>,
}

impl Executor {
    pub fn new(settings: ExecutorSettings, limits: JointLimits, measured: &DriverState) -> Self {
        let command = DriverCommand {
            positions_rad: measured.positions_rad,
            velocities_rad_s: [0.0; 6],
            gripper: GripperTarget {
                width_m: measured.gripper_width_m,
                close: false,
            },
        };
        Self {
            settings,
            limits,
            mode: ExecutorMode::Idle,
            queue: VecDeque::with_capacity(settings.queue_capacity),
            active: None,
            spent: VecDeque::with_capacity(settings.queue_capacity + 1),
            time_scale: 1.0,
            target_scale: 1.0,
            drop_when_stopped: false,
            command,
            previous_command: command,
            open_plan: None,
            last_abort: FailureReason::None,
            plans_done: 0,
            last_done_plan: 0,
            part_to_place: None,
        }
    }

    pub fn mode(&self) -> ExecutorMode {
        self.mode
    }

    /// The command of the last tick.
    pub fn command(&self) -> &DriverCommand {
        &self.command
    }

    pub fn status(&self) -> ExecutorStatus {
        let (plan_id, segment, waypoint) = match &self.active {
            Some(a) => (
                a.segment.plan_id,
                a.segment.segment_index,
                a.waypoint as u32,
            ),
            None => (0, 0, 0),
        };
        ExecutorStatus {
            mode: self.mode,
            plan_id,
            segment,
            waypoint,
            queued: self.queue.len() as u32,
            last_abort: self.last_abort,
            plans_done: self.plans_done,
            last_done_plan: self.last_done_plan,
        }
    }

    /// Where a new segment would start: the end of the last queued segment, or the
    /// current command at rest.
    pub fn segment_start(&self) -> SegmentStart {
        let last = self
            .queue
            .back()
            .or(self.active.as_ref().map(|a| &a.segment));
        match last {
            Some(segment) => {
                let end = segment.waypoints()[segment.waypoints().len() - 1];
                SegmentStart {
                    positions_rad: end.positions_rad,
                    velocities_rad_s: end.velocities_rad_s,
                    continues: self.open_plan,
                }
            }
            None => SegmentStart {
                positions_rad: self.command.positions_rad,
                velocities_rad_s: [0.0; 6],
                continues: self.open_plan,
            },
        }
    }

    /// Validates and queues `segment`. On rejection nothing changes and the segment comes
    /// back with the reason.
    pub fn submit(
        &mut self,
        segment: Box<TrajectorySegment>,
    ) -> Result<(), (Rejection, Box<TrajectorySegment>)> {
        let refuse = |text: String| Rejection {
            reason: cell_ipc::RejectReason::NotReady,
            waypoint: None,
            joint: None,
            text,
        };
        if matches!(self.mode, ExecutorMode::Fault | ExecutorMode::Stopping) {
            let why = refuse(format!(
                "executor is {}; send reset (fault) or wait for the stop",
                self.mode.name()
            ));
            return Err((why, segment));
        }
        if self.queue.len() >= self.settings.queue_capacity {
            let why = Rejection {
                reason: cell_ipc::RejectReason::Capacity,
                waypoint: None,
                joint: None,
                text: format!(
                    "{} segments are queued already; wait for one to start",
                    self.queue.len()
                ),
            };
            return Err((why, segment));
        }
        if let Err(why) = validate_segment(
            &segment,
            &self.limits,
            &self.segment_start(),
            self.settings.continuity_tolerance_rad,
        ) {
            return Err((why, segment));
        }
        let last = segment.segment_index + 1 == segment.segment_count;
        self.open_plan = if last {
            None
        } else {
            Some((segment.plan_id, segment.segment_index))
        };
        self.queue.push_back(segment);
        Ok(())
    }

    /// An operator command; returns the mode after it.
    pub fn apply(
        &mut self,
        kind: CommandKind,
        measured: &DriverState,
    ) -> Result<ExecutorMode, String> {
        match kind {
            CommandKind::Stop => {
                if self.active.is_some() {
                    self.target_scale = 0.0;
                    self.drop_when_stopped = true;
                    self.mode = ExecutorMode::Stopping;
                } else {
                    self.drop_all(FailureReason::Stopped);
                    self.mode = ExecutorMode::Holding;
                }
            }
            CommandKind::Hold => {
                self.target_scale = 0.0;
                if self.active.is_some() {
                    self.mode = ExecutorMode::Stopping;
                } else {
                    self.mode = ExecutorMode::Holding;
                }
            }
            CommandKind::Resume => {
                if self.mode == ExecutorMode::Fault {
                    return Err("a fault needs reset, not resume".into());
                }
                self.target_scale = 1.0;
                self.drop_when_stopped = false;
                self.mode = if self.active.is_some() || !self.queue.is_empty() {
                    ExecutorMode::Executing
                } else {
                    ExecutorMode::Idle
                };
            }
            CommandKind::Reset => {
                self.drop_all(self.last_abort);
                self.command.positions_rad = measured.positions_rad;
                self.command.velocities_rad_s = [0.0; 6];
                self.time_scale = 1.0;
                self.target_scale = 1.0;
                self.drop_when_stopped = false;
                self.mode = ExecutorMode::Idle;
            }
        }
        Ok(self.mode)
    }

    /// A part pose the driver should place before this tick's command, if any.
    pub fn take_part_to_place(&mut self) -> Option<Isometry3<f64>> {
        self.part_to_place.take()
    }

    /// A segment done with, to be freed off the control thread.
    pub fn take_spent(&mut self) -> Option<Box<TrajectorySegment>> {
        self.spent.pop_front()
    }

    fn drop_all(&mut self, reason: FailureReason) {
        if let Some(a) = self.active.take() {
            self.spent.push_back(a.segment);
        }
        while let Some(s) = self.queue.pop_front() {
            self.spent.push_back(s);
        }
        self.open_plan = None;
        if reason != FailureReason::None {
            self.last_abort = reason;
        }
    }

    /// One control period of `dt_s`: returns the command to send.
    pub fn tick(&mut self, dt_s: f64, measured: &DriverState) -> DriverCommand {
        // Path tolerance against what the driver was told last tick.
        let tracking = (0..6)
            .map(|j| (measured.positions_rad[j] - self.previous_command.positions_rad[j]).abs())
            .fold(0.0, f64::max);
        if tracking > self.settings.path_tolerance_rad && self.mode != ExecutorMode::Fault {
            self.drop_all(FailureReason::PathTolerance);
            self.command.positions_rad = measured.positions_rad;
            self.command.velocities_rad_s = [0.0; 6];
            self.mode = ExecutorMode::Fault;
        }
        match self.mode {
            ExecutorMode::Fault | ExecutorMode::Holding => self.command.velocities_rad_s = [0.0; 6],
            ExecutorMode::Idle | ExecutorMode::Executing | ExecutorMode::Stopping => {
                self.follow(dt_s)
            }
        }
        self.previous_command = self.command;
        self.command
    }

    fn follow(&mut self, dt_s: f64) {
        // The trajectory clock's speed ramps towards its target (time scaling).
        let step = self.settings.time_scale_rate * dt_s;
        self.time_scale += (self.target_scale - self.time_scale).clamp(-step, step);
        if self.active.is_none() {
            if self.braking(dt_s) {
                return;
            }
            match self.queue.pop_front() {
                Some(segment) => {
                    if segment.flags & SEGMENT_SETS_PART_POSE_FLAG != 0 {
                        self.part_to_place = Some(segment.part_pose.to_isometry());
                    }
                    self.active = Some(Active {
                        segment,
                        t: 0.0,
                        next_gripper: 0,
                        waypoint: 0,
                    });
                    if self.mode == ExecutorMode::Idle {
                        self.mode = ExecutorMode::Executing;
                    }
                }
                None => {
                    self.command.velocities_rad_s = [0.0; 6];
                    if self.mode == ExecutorMode::Stopping {
                        self.mode = ExecutorMode::Holding;
                    }
                    return;
                }
            }
        }
        let Some(active) = self.active.as_mut() else {
            return;
        };
        active.t += dt_s * self.time_scale;
        let waypoints = active.segment.waypoints();
        let (q, qd, k) = sample(waypoints, active.t);
        active.waypoint = k;
        while active.next_gripper < waypoints.len()
            && waypoints[active.next_gripper].time_from_start_s <= active.t
        {
            let w = &waypoints[active.next_gripper];
            match GripperCommand::try_from(w.gripper) {
                Ok(GripperCommand::Open) => {
                    self.command.gripper = GripperTarget {
                        width_m: w.gripper_width_m.min(self.settings.stroke_m),
                        close: false,
                    }
                }
                Ok(GripperCommand::Close) => {
                    self.command.gripper = GripperTarget {
                        width_m: w.gripper_width_m,
                        close: true,
                    }
                }
                _ => {}
            }
            active.next_gripper += 1;
        }
        self.command.positions_rad = q;
        self.command.velocities_rad_s = qd.map(|v| v * self.time_scale);
        let end = waypoints[waypoints.len() - 1].time_from_start_s;
        if self.time_scale == 0.0 && self.target_scale == 0.0 {
            self.command.velocities_rad_s = [0.0; 6];
            if self.drop_when_stopped {
                self.drop_all(FailureReason::Stopped);
                self.drop_when_stopped = false;
                self.time_scale = 1.0;
                self.target_scale = 1.0;
            }
            self.mode = ExecutorMode::Holding;
            return;
        }
        if active.t >= end {
            self.finish_segment();
        }
    }

    fn finish_segment(&mut self) {
        let Some(done) = self.active.take() else {
            return;
        };
        let last_of_plan = done.segment.segment_index + 1 == done.segment.segment_count;
        if last_of_plan {
            self.plans_done += 1;
            self.last_done_plan = done.segment.plan_id;
        }
        self.spent.push_back(done.segment);
        if self.queue.is_empty() {
            if self.mode == ExecutorMode::Executing && !last_of_plan {
                // Underrun: the plan goes on but nothing more arrived.
                self.mode = ExecutorMode::Stopping;
            } else if self.mode == ExecutorMode::Executing {
                self.mode = ExecutorMode::Idle;
            }
        }
    }

    /// Brakes along the current velocity after an underrun; true while still moving.
    fn braking(&mut self, dt_s: f64) -> bool {
        if self.command.velocities_rad_s.iter().all(|v| *v == 0.0) {
            return false;
        }
        for j in 0..6 {
            let v = self.command.velocities_rad_s[j];
            let dv = self.settings.stop_deceleration_rad_s2[j] * dt_s;
            let slower = if v.abs() <= dv {
                0.0
            } else {
                v - dv * v.signum()
            };
            let q = self.command.positions_rad[j] + 0.5 * (v + slower) * dt_s;
            self.command.positions_rad[j] =
                q.clamp(self.limits.lower_rad[j], self.limits.upper_rad[j]);
            self.command.velocities_rad_s[j] = slower;
        }
        true
    }
}

#[cfg(test)]
mod tests;
