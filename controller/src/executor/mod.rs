//! The executor's control logic, free of threads and IPC so it can be tested tick by tick.
//!
//! [`Executor::submit`] queues segments that [`check_segment`](crate::trajectory::check_segment)
//! already passed (on the IPC thread), after checking their sequence and continuity against
//! the live state; [`Executor::tick`] runs one control period: interpolate the active
//! segment, hand over to the next one at a segment boundary, apply gripper commands as
//! their waypoints pass, watch the measurement and the path tolerance, and handle
//! stop/hold/resume/reset and stream underrun. Nothing here allocates after
//! [`Executor::new`] or formats text: refusals are values ([`Rejection`], [`CommandRefusal`]).
//!
//! Stops along the path use time scaling: the trajectory clock slows to zero, so the arm
//! decelerates on its planned (collision-checked) path, as fast as every joint's
//! acceleration limit allows ([`ramp`]); the operator's speed override scales the same
//! clock. A plan is done when its arm has settled at its last waypoint within the goal
//! tolerances (and its part rests); one that does not within the goal time is aborted
//! `goal_tolerance_violated`, naming the joint. A segment whose successor of the
//! same plan is queued hands over on the tick it ends, carrying the clock on, so a plan
//! split into segments runs exactly as if it were one. When the successor is missing
//! (underrun), the clock ramps down in time to stop at the segment's end, the arm holds
//! there, and the plan resumes when the segment arrives or is aborted (`underrun`) after
//! the timeout. Only a segment too short to stop on ends moving; then the arm brakes along
//! its last velocity and the plan is aborted, since no path is left to follow.

mod commands;
pub mod control_loop;
mod follow;
mod health;
mod orders;
mod ramp;
mod realtime;
pub mod server;
mod settings;
pub mod setup;
mod submit;
mod tick_clock;

use std::collections::VecDeque;

use cell_ipc::{ExecutorMode, FailureReason, TrajectorySegment};
use cell_sim::PartPlacement;

pub use orders::{CommandRefusal, ExecutorStatus, Order};
pub use settings::{ExecutorSettings, GoalTolerance, PATH_LOOKAHEAD_TICKS, PATH_WINDOW_TICKS};

use crate::driver::{DriverCommand, DriverState, GripperHealth, GripperTarget, Joints};
use crate::trajectory::SegmentStart;

/// A joint this slow is standing (rad/s): stopping from it takes no measurable deceleration.
const REST_RAD_S: f64 = 1e-9;

struct Active {
    segment: Box<TrajectorySegment>,
    t: f64,
    /// The plan's clock when this segment began (trajectory time since its first one).
    plan_t0: f64,
    /// Next waypoint whose gripper command has not been applied.
    next_gripper: usize,
    waypoint: usize,
}

impl Active {
    fn new(segment: Box<TrajectorySegment>, t: f64, plan_t0: f64) -> Self {
        Self {
            segment,
            t,
            plan_t0,
            next_gripper: 0,
            waypoint: 0,
        }
    }

    fn end_s(&self) -> f64 {
        let w = self.segment.waypoints();
        w[w.len() - 1].time_from_start_s
    }

    fn last_of_plan(&self) -> bool {
        self.segment.segment_index + 1 == self.segment.segment_count
    }

    /// Whether the segment ends standing (to rounding: a sampled sine ends at 1e-16).
    fn ends_at_rest(&self) -> bool {
        let w = self.segment.waypoints();
        w[w.len() - 1]
            .velocities_rad_s
            .iter()
            .all(|v| v.abs() <= REST_RAD_S)
    }
}

/// Where an operator's stop was given.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum StoppedBy {
    /// On the arm's own host (`cell stop` there): only a resume or reset there lifts it.
    ItsHost,
    /// On the planner's host, carried by the bridge.
    PlannerHost,
}

/// Why the trajectory clock is ramping to (or held at) zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pause {
    None,
    /// An operator's hold: queued motion waits for resume.
    Operator,
    /// The plan's next segment has not arrived.
    Underrun,
    /// A stop: everything is dropped once the arm stands.
    Stop,
}

/// The control logic of one arm.
pub struct Executor {
    settings: ExecutorSettings,
    mode: ExecutorMode,
    queue: VecDeque<Box<TrajectorySegment>>,
    active: Option<Active>,
    /// Segments finished or dropped, handed back for reuse off the control thread.
    spent: VecDeque<Box<TrajectorySegment>>,
    time_scale: f64,
    target_scale: f64,
    /// The operator's speed override: the rate the clock runs at when nothing pauses it.
    speed: f64,
    /// The last stop was the operator's, and where it was given: the arm stays stopped
    /// until resume or reset (from its own host, when it was stopped there).
    operator_stopped: Option<StoppedBy>,
    pause: Pause,
    underrun_waited_s: f64,
    command: DriverCommand,
    /// Positions commanded over the last [`PATH_WINDOW_TICKS`] ticks, newest at `recent_head`.
    recent: [Joints; PATH_WINDOW_TICKS],
    recent_head: usize,
    /// (plan, segment) of the last accepted segment of an open plan.
    open_plan: Option<(u64, u32)>,
    last_abort: FailureReason,
    last_aborted_plan: u64,
    plans_done: u64,
    last_done_plan: u64,
    /// Which part rests where when the next segment starts, for the driver.
    part_to_place: Option<PartPlacement>,
    /// The part placed last (the scene's part).
    scene_part: Option<PartPlacement>,
    /// A plan whose motion has ended, waiting for its part to come to rest.
    settling: Option<Settling>,
    /// The jaws were told to close on the part; the next move expects it held.
    expect_grip: bool,
    /// From the last measurement: whether the hand holds the part, and how long the part
    /// has rested.
    part_attached: bool,
    part_rest_s: f64,
    /// The driver's hand collisions counted so far: a new one faults.
    hand_collisions: u32,
    /// The gripper is activating (at start or after a reset): no segment starts.
    gripper_activating: bool,
    abort_joint: u32,
    abort_error: f64,
    stop_distance_rad: f64,
    /// An accepted replacement, waiting for its time (the replacement is queued right
    /// behind the old plan's segment that holds that time).
    switch: Option<Switch>,
    /// The fault is the robot's (silent, motors off, EGM or RAPID stopped): until the
    /// reset, the hold is wherever the robot reports itself, so a controller that comes
    /// back is never driven to a command it did not take.
    hold_on_robot: bool,
}

/// Where the running plan gives way to its replacement.
#[derive(Debug, Clone, Copy)]
struct Switch {
    plan: u64,
    segment: u32,
    /// On that segment's own clock (s).
    at_s: f64,
}

/// A plan's motion has ended; it completes when its arm has arrived and its part rests.
#[derive(Debug, Clone, Copy)]
struct Settling {
    plan: u64,
    waited_s: f64,
    /// The plan's last waypoint.
    goal: Joints,
    /// The arm has been within the goal tolerances.
    arrived: bool,
}

impl Executor {
    pub fn new(settings: ExecutorSettings, measured: &DriverState) -> Self {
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
            mode: ExecutorMode::Idle,
            queue: VecDeque::with_capacity(settings.queue_capacity),
            active: None,
            spent: VecDeque::with_capacity(2 * (settings.queue_capacity + 1)),
            time_scale: 1.0,
            target_scale: 1.0,
            speed: 1.0,
            operator_stopped: None,
            pause: Pause::None,
            underrun_waited_s: 0.0,
            command,
            recent: [command.positions_rad; PATH_WINDOW_TICKS],
            recent_head: 0,
            open_plan: None,
            last_abort: FailureReason::None,
            last_aborted_plan: 0,
            plans_done: 0,
            last_done_plan: 0,
            part_to_place: None,
            scene_part: None,
            settling: None,
            expect_grip: false,
            part_attached: measured.part_attached,
            part_rest_s: measured.part_rest_s,
            hand_collisions: measured.hand_collisions,
            gripper_activating: measured.gripper == GripperHealth::Activating,
            abort_joint: 0,
            abort_error: 0.0,
            stop_distance_rad: 0.0,
            switch: None,
            hold_on_robot: false,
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
            last_aborted_plan: self.last_aborted_plan,
            plans_done: self.plans_done,
            last_done_plan: self.last_done_plan,
            speed_fraction: self.speed,
            time_scale: self.time_scale,
            operator_hold: self.pause == Pause::Operator
                || self.speed == 0.0
                || (self.operator_stopped.is_some()
                    && matches!(self.mode, ExecutorMode::Stopping | ExecutorMode::Holding)),
            abort_joint: self.abort_joint,
            abort_error: self.abort_error,
            stop_distance_rad: self.stop_distance_rad,
        }
    }

    /// Where a new segment would start: the end of the last queued (or the running)
    /// segment, or the current command at rest.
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

    /// A part the driver should place before this tick's command, if any. From then on
    /// it is the scene's part ([`Self::scene_part`]).
    pub fn take_part_to_place(&mut self) -> Option<PartPlacement> {
        let part = self.part_to_place.take();
        if part.is_some() {
            self.scene_part = part;
        }
        part
    }

    /// The part the last task placed in the scene, if any (its pose there is the
    /// driver's to measure).
    pub fn scene_part(&self) -> Option<&PartPlacement> {
        self.scene_part.as_ref()
    }

    /// What `measured` says of the scene's part: none, held, still or moving (still for
    /// the physics' rest time).
    pub fn part_status(&self, measured: &DriverState) -> cell_ipc::PartStatus {
        use cell_ipc::PartStatus;
        match (
            self.scene_part.is_some() && measured.part_pose.is_some(),
            measured.part_attached,
        ) {
            (false, _) => PartStatus::Absent,
            (true, true) => PartStatus::Held,
            (true, false) if measured.part_rest_s >= self.settings.rest_time_s => {
                PartStatus::Resting
            }
            (true, false) => PartStatus::Moving,
        }
    }

    /// A segment done with, to be reused off the control thread.
    pub fn take_spent(&mut self) -> Option<Box<TrajectorySegment>> {
        self.spent.pop_front()
    }

    /// The path the clock runs along now: the active segment, and the next one of its
    /// plan when queued.
    fn path(&self) -> Option<ramp::Path<'_>> {
        let active = self.active.as_ref()?;
        let (plan, index) = (active.segment.plan_id, active.segment.segment_index);
        let next = self
            .queue
            .front()
            .filter(|s| s.plan_id == plan && s.segment_index == index + 1)
            .map(|s| s.waypoints());
        Some(ramp::Path {
            first: active.segment.waypoints(),
            next,
        })
    }

    /// What a stop beginning now would take, were it to begin this tick.
    fn stop_prediction(&self, dt_s: f64) -> Option<ramp::StopPrediction> {
        let path = self.path()?;
        let t = self.active.as_ref()?.t;
        ramp::predict_stop(
            path,
            t,
            self.time_scale,
            &self.command.velocities_rad_s,
            &self.settings.ramp_acceleration_rad_s2,
            dt_s,
        )
    }

    /// Records how far the stop beginning now will take the arm.
    fn predict_stop_distance(&mut self) {
        self.stop_distance_rad = match self.stop_prediction(self.settings.tick_s) {
            Some(stop) => stop.travel_rad,
            None if self.active.is_none() => 0.0,
            None => -1.0,
        };
    }

    /// Drops all motion; an open plan ends with `reason`.
    fn drop_all(&mut self, reason: FailureReason) {
        let plan = self
            .active
            .as_ref()
            .map(|a| a.segment.plan_id)
            .or(self.queue.front().map(|s| s.plan_id))
            .or(self.open_plan.map(|(plan, _)| plan))
            .or(self.settling.map(|s| s.plan));
        self.settling = None;
        self.expect_grip = false;
        self.switch = None;
        if let Some(a) = self.active.take() {
            self.spent.push_back(a.segment);
        }
        while let Some(s) = self.queue.pop_front() {
            self.spent.push_back(s);
        }
        self.open_plan = None;
        self.underrun_waited_s = 0.0;
        if let Some(plan) = plan {
            self.last_abort = reason;
            self.last_aborted_plan = plan;
            self.abort_joint = 0;
            self.abort_error = 0.0;
        }
    }
}

#[cfg(test)]
mod tests;
