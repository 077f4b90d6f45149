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

pub mod control_loop;
mod follow;
mod ramp;
mod realtime;
pub mod server;
pub mod setup;

use std::collections::VecDeque;

use cell_ipc::{
    CommandKind, CommandOrigin, ExecutorMode, FailureReason, SEGMENT_REPLACES_FLAG,
    TrajectorySegment,
};
use cell_sim::PartPlacement;

use follow::not_ready;

use crate::driver::{DriverCommand, DriverState, GripperHealth, GripperTarget, Joints};
use crate::trajectory::{Continuity, Problem, Rejection, SegmentStart, check_continuation};

/// When a plan's arm counts as arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalTolerance {
    /// Every joint this close to the plan's last waypoint (rad) ...
    pub position_rad: Joints,
    /// ... and slower than this (rad/s) ...
    pub velocity_rad_s: Joints,
    /// ... within this long after the last segment's clock ended (s).
    pub time_s: f64,
}

/// Settings of the control logic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExecutorSettings {
    /// Per joint (rad).
    pub path_tolerance_rad: Joints,
    /// How closely a segment must continue the motion before it.
    pub continuity: Continuity,
    pub goal: GoalTolerance,
    /// Braking deceleration per joint (rad/s²), when no path is left to stop on.
    pub stop_deceleration_rad_s2: Joints,
    /// No joint's commanded acceleration exceeds this while the trajectory clock changes
    /// its rate (a stop, a hold, a speed change) (rad/s²).
    pub ramp_acceleration_rad_s2: Joints,
    pub stroke_m: f64,
    /// Position limits, for clamping the braking fallback.
    pub lower_rad: Joints,
    pub upper_rad: Joints,
    /// Most segments queued (accepted, not started).
    pub queue_capacity: usize,
    /// The control period the stop predictions tick at (s).
    pub tick_s: f64,
    /// How long the arm holds at an underrun for the plan's next segment (s).
    pub underrun_timeout_s: f64,
    /// A plan is complete once its part has rested this long after its last motion (s)...
    pub rest_time_s: f64,
    /// ... or once this long has passed waiting for it (s); the planner then judges the
    /// pose the part has.
    pub settle_timeout_s: f64,
}

/// Ticks of commanded path the measurement is checked against (16 ms at 250 Hz)...
pub const PATH_WINDOW_TICKS: usize = 4;
/// ... and ticks ahead of the last command, along its velocity (8 ms).
pub const PATH_LOOKAHEAD_TICKS: usize = 2;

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

/// An operator's command, as the control logic takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Order {
    /// An operator's stop: the arm stays stopped until the operator resumes or resets.
    Stop,
    /// A stop the cell's own software sent: the planner may reset the arm to go on.
    CellStop,
    Hold,
    Resume,
    Reset,
    /// The speed override: the clock's rate, 0 … 1 (clamped).
    Speed(f64),
}

impl Order {
    /// The order a validated command message carries.
    pub fn of(kind: CommandKind, origin: CommandOrigin, speed_fraction: f64) -> Self {
        match kind {
            CommandKind::Stop if origin == CommandOrigin::Cell => Order::CellStop,
            CommandKind::Stop => Order::Stop,
            CommandKind::Hold => Order::Hold,
            CommandKind::Resume => Order::Resume,
            CommandKind::Reset => Order::Reset,
            CommandKind::Speed => Order::Speed(speed_fraction),
        }
    }
}

/// An operator command the executor does not take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandRefusal {
    /// Resume after a fault: only a reset clears a fault.
    ResumeInFault,
    /// Reset while the robot cannot be commanded: the fault's cause is still there.
    RobotNotReady(FailureReason),
    /// Reset while the arm moves: it would stop dead, beyond any acceleration limit.
    Moving(ExecutorMode),
}

impl std::fmt::Display for CommandRefusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CommandRefusal::ResumeInFault => write!(f, "a fault needs reset, not resume"),
            CommandRefusal::RobotNotReady(why) => {
                write!(f, "the robot cannot be commanded yet: {}", why.name())
            }
            CommandRefusal::Moving(mode) => write!(
                f,
                "the arm is moving ({}): stop or hold it first, then reset",
                mode.name()
            ),
        }
    }
}

/// What the executor is doing, for the state message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExecutorStatus {
    pub mode: ExecutorMode,
    pub plan_id: u64,
    pub segment: u32,
    pub waypoint: u32,
    pub queued: u32,
    /// The last abort's reason and the plan it ended (0 before any).
    pub last_abort: FailureReason,
    pub last_aborted_plan: u64,
    /// Plans that finished their last segment, and the id of the latest.
    pub plans_done: u64,
    pub last_done_plan: u64,
    /// The operator's speed override and the clock's rate now.
    pub speed_fraction: f64,
    pub time_scale: f64,
    /// The operator keeps the arm still on purpose (a hold, or speed 0).
    pub operator_hold: bool,
    /// The joint (1 … 6) the last abort names, 0 for none, and its error (rad).
    pub abort_joint: u32,
    pub abort_error: f64,
    /// The largest joint travel the last stop or hold was predicted to need (rad);
    /// negative when it could not be predicted.
    pub stop_distance_rad: f64,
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
    /// The last stop was the operator's: the arm stays stopped until resume or reset.
    operator_stopped: bool,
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
            operator_stopped: false,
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
                || (self.operator_stopped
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

    /// Queues a segment that passed [`check_segment`](crate::trajectory::check_segment),
    /// when it continues what the arm will be doing. On rejection nothing changes and the
    /// segment comes back with the reason.
    pub fn submit(
        &mut self,
        segment: Box<TrajectorySegment>,
    ) -> Result<(), (Rejection, Box<TrajectorySegment>)> {
        let refuse = |problem, reason| Rejection {
            reason,
            waypoint: None,
            joint: None,
            problem,
        };
        // After a stop the arm holds until resume or reset; a segment queued then would
        // wait there unseen, so it is refused like one sent during the stop.
        let stopped = self.mode == ExecutorMode::Holding && self.pause == Pause::None;
        if self.mode == ExecutorMode::Fault || self.pause == Pause::Stop || stopped {
            let why = refuse(
                Problem::NotReady { mode: self.mode },
                cell_ipc::RejectReason::NotReady,
            );
            return Err((why, segment));
        }
        if self.queue.len() >= self.settings.queue_capacity {
            let why = refuse(
                Problem::QueueFull {
                    queued: self.queue.len() as u32,
                },
                cell_ipc::RejectReason::Capacity,
            );
            return Err((why, segment));
        }
        if segment.flags & SEGMENT_REPLACES_FLAG != 0 {
            return self.submit_replacement(segment);
        }
        if let Err(why) =
            check_continuation(&segment, &self.segment_start(), &self.settings.continuity)
        {
            return Err((why, segment));
        }
        let last = segment.segment_index + 1 == segment.segment_count;
        self.open_plan = if last {
            None
        } else {
            Some((segment.plan_id, segment.segment_index))
        };
        self.queue.push_back(segment);
        if self.pause == Pause::Underrun {
            // The late segment arrived: the clock ramps back up along the path, or starts
            // at full speed when the arm waits at a segment end that is at rest anyway.
            if self
                .active
                .as_ref()
                .is_some_and(|a| a.t >= a.end_s() && a.ends_at_rest())
            {
                self.time_scale = self.speed;
            }
            self.pause = Pause::None;
            self.target_scale = self.speed;
            self.underrun_waited_s = 0.0;
            self.mode = ExecutorMode::Executing;
        }
        Ok(())
    }

    /// A new plan's first segment that replaces the running plan from a time on its clock:
    /// accepted when that plan runs, the time is still ahead and already streamed, and the
    /// segment starts at the running motion's position and velocity there. The old
    /// plan's segments after that time are dropped; the replacement waits behind the one
    /// holding it.
    fn submit_replacement(
        &mut self,
        segment: Box<TrajectorySegment>,
    ) -> Result<(), (Rejection, Box<TrajectorySegment>)> {
        let (old, at_s) = (segment.replaces_plan_id, segment.replace_at_s);
        let refusal = |problem| Rejection {
            reason: cell_ipc::RejectReason::Replacement,
            waypoint: None,
            joint: None,
            problem,
        };
        let running = self.active.as_ref().map_or(0, |a| a.segment.plan_id);
        let Some(active) = self.active.as_ref().filter(|_| running == old) else {
            let why = refusal(Problem::ReplaceNotRunning {
                replaces: old,
                running,
            });
            return Err((why, segment));
        };
        if self.switch.is_some() {
            return Err((refusal(Problem::ReplacePending { plan: old }), segment));
        }
        let now_s = active.plan_t0 + active.t;
        if at_s <= now_s + self.settings.tick_s {
            return Err((refusal(Problem::ReplaceTooLate { at_s, now_s }), segment));
        }
        // The segment of the old plan that holds `at_s`: the active one (position 0) or
        // one queued behind it (position k + 1).
        let chain = std::iter::once(&active.segment).chain(self.queue.iter());
        let mut t0 = active.plan_t0;
        let mut previous: Option<u32> = None;
        let mut complete = false;
        let mut found = None;
        for (position, s) in chain.enumerate() {
            let follows = previous.is_none_or(|p| s.plan_id == old && s.segment_index == p + 1);
            if !follows {
                break;
            }
            let w = s.waypoints();
            let end = w[w.len() - 1].time_from_start_s;
            if at_s <= t0 + end {
                found = Some((position, s.segment_index, at_s - t0));
                break;
            }
            t0 += end;
            previous = Some(s.segment_index);
            complete = s.segment_index + 1 == s.segment_count;
        }
        let Some((position, index, local_s)) = found else {
            let why = refusal(Problem::ReplaceBeyondMotion {
                at_s,
                known_s: t0,
                plan_complete: complete,
            });
            return Err((why, segment));
        };
        let holder = if position == 0 {
            &active.segment
        } else {
            &self.queue[position - 1]
        };
        let (q, qd, _) = crate::trajectory::sample(holder.waypoints(), local_s);
        let there = SegmentStart {
            positions_rad: q,
            velocities_rad_s: qd,
            continues: None,
        };
        if let Err(why) = check_continuation(&segment, &there, &self.settings.continuity) {
            return Err((why, segment));
        }
        while self.queue.len() > position {
            if let Some(dropped) = self.queue.pop_back() {
                self.spent.push_back(dropped);
            }
        }
        self.switch = Some(Switch {
            plan: old,
            segment: index,
            at_s: local_s,
        });
        self.open_plan =
            (segment.segment_count > 1).then_some((segment.plan_id, segment.segment_index));
        self.queue.push_back(segment);
        Ok(())
    }

    /// An operator command; returns the mode after it.
    pub fn apply(
        &mut self,
        order: Order,
        measured: &DriverState,
    ) -> Result<ExecutorMode, CommandRefusal> {
        match order {
            Order::Speed(fraction) => {
                self.speed = if fraction.is_finite() {
                    fraction.clamp(0.0, 1.0)
                } else {
                    self.speed
                };
                if self.pause == Pause::None && self.mode != ExecutorMode::Fault {
                    self.target_scale = self.speed;
                }
            }
            Order::Stop | Order::CellStop => {
                // An operator's stop stands until the operator lifts it; the cell's own
                // does not override one.
                self.operator_stopped |= order == Order::Stop;
                if self.mode == ExecutorMode::Fault {
                    self.drop_all(FailureReason::Stopped);
                } else if self.active.is_some() {
                    self.predict_stop_distance();
                    self.pause = Pause::Stop;
                    self.target_scale = 0.0;
                    self.mode = ExecutorMode::Stopping;
                } else {
                    self.drop_all(FailureReason::Stopped);
                    self.pause = Pause::None;
                    self.mode = ExecutorMode::Holding;
                }
            }
            Order::Hold => {
                if self.mode != ExecutorMode::Fault && self.pause != Pause::Stop {
                    if self.pause != Pause::Operator {
                        self.predict_stop_distance();
                    }
                    self.pause = Pause::Operator;
                    self.target_scale = 0.0;
                    self.mode = if self.active.is_some() && self.time_scale > 0.0 {
                        ExecutorMode::Stopping
                    } else {
                        ExecutorMode::Holding
                    };
                }
            }
            Order::Resume => {
                if self.mode == ExecutorMode::Fault {
                    return Err(CommandRefusal::ResumeInFault);
                }
                self.operator_stopped = false;
                if self.pause != Pause::Stop {
                    self.pause = Pause::None;
                    self.target_scale = self.speed;
                    self.underrun_waited_s = 0.0;
                    self.mode = if self.active.is_some() || !self.queue.is_empty() {
                        ExecutorMode::Executing
                    } else {
                        ExecutorMode::Idle
                    };
                }
            }
            Order::Reset => {
                if let Some(why) = not_ready(measured.health) {
                    return Err(CommandRefusal::RobotNotReady(why));
                }
                let moving = self.command.velocities_rad_s.iter().any(|v| *v != 0.0);
                if moving && self.mode != ExecutorMode::Fault {
                    return Err(CommandRefusal::Moving(self.mode));
                }
                self.operator_stopped = false;
                self.hold_on_robot = false;
                self.drop_all(FailureReason::Stopped);
                if measured.positions_rad.iter().all(|q| q.is_finite()) {
                    self.command.positions_rad = measured.positions_rad;
                }
                self.command.velocities_rad_s = [0.0; 6];
                self.recent = [self.command.positions_rad; PATH_WINDOW_TICKS];
                self.time_scale = self.speed;
                self.target_scale = self.speed;
                self.pause = Pause::None;
                self.mode = ExecutorMode::Idle;
            }
        }
        Ok(self.mode)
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
