//! Enumerations that travel as `u32` codes.
//!
//! A Rust enum read from shared memory with an unknown discriminant is undefined
//! behaviour, so messages carry plain integers and receivers decode them with `TryFrom`,
//! which fails for codes they do not know.

/// A code that does not name any variant of the enum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} code {code}")]
pub struct UnknownCode {
    pub what: &'static str,
    pub code: u32,
}

macro_rules! wire_enum {
    ($(#[$meta:meta])* $name:ident, $what:literal { $($(#[$vmeta:meta])* $variant:ident = $code:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u32)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $code),+
        }

        impl $name {
            /// All variants, in code order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The wire code.
            pub const fn code(self) -> u32 {
                self as u32
            }

            /// Lower-case name for logs and JSON.
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => stringify!($variant)),+
                }
            }
        }

        impl TryFrom<u32> for $name {
            type Error = UnknownCode;
            fn try_from(code: u32) -> Result<Self, UnknownCode> {
                match code {
                    $($code => Ok($name::$variant),)+
                    _ => Err(UnknownCode { what: $what, code }),
                }
            }
        }
    };
}

wire_enum! {
    /// Which intermediate placements the planner may use.
    SupportMode, "support mode" {
        /// Flat on the table only.
        Planar = 0,
        /// Leaning on the support pin only.
        Pin = 1,
        /// Both.
        Mixed = 2,
    }
}

wire_enum! {
    /// The life of a placement request, as seen by its client.
    PlanEventKind, "plan event" {
        /// Queued for planning.
        Accepted = 1,
        /// A sequence was found; `regrasps` and `duration_s` are set.
        Planned = 2,
        /// Motion is running; `progress` is set.
        Executing = 3,
        /// The part is at its goal. Terminal.
        Done = 4,
        /// No plan exists or the request was invalid; `reason` says why. Terminal.
        Failed = 5,
        /// Execution stopped before the goal; `reason` says why. Terminal.
        Aborted = 6,
    }
}

impl PlanEventKind {
    /// Whether no further event follows this one.
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            PlanEventKind::Done | PlanEventKind::Failed | PlanEventKind::Aborted
        )
    }
}

wire_enum! {
    /// Why a request failed or was aborted.
    FailureReason, "failure reason" {
        None = 0,
        InvalidRequest = 1,
        UnknownArm = 2,
        UnknownObject = 3,
        StartUnreachable = 4,
        GoalUnreachable = 5,
        NoCommonGrasp = 6,
        GraphDisconnected = 7,
        ExecutorGone = 8,
        ExecutorRejected = 9,
        PathTolerance = 10,
        Stopped = 11,
        QueueFull = 12,
        Internal = 13,
        /// The plan's next segment did not arrive within the executor's underrun timeout.
        Underrun = 14,
        /// The executor showed no progress on the plan for the planner's stall timeout.
        ExecutorStalled = 15,
        /// The driver measured a NaN or infinite joint value.
        InvalidMeasurement = 16,
        /// No message from the robot controller within the driver's timeout (EGM).
        RobotSilent = 17,
        /// The robot controller reports its motors off.
        MotorsOff = 18,
        /// The robot controller's EGM motion is not running (stopped or in error).
        EgmNotRunning = 19,
        /// The robot controller's RAPID program is stopped.
        RapidStopped = 20,
        /// The link to a remote arm's host was lost during the plan (the arm stops on its
        /// path and holds).
        LinkLost = 21,
        /// The jaws closed where the plan expected the part and hold nothing (physics):
        /// the grasp missed it. Reported at the lift, before the arm carries nothing away.
        GraspMissed = 22,
        /// The plan ran to its end but the part came to rest off its goal by more than the
        /// cell's `[tasks]` tolerances (physics: a slip, a topple, a drop).
        PartOffGoal = 23,
        /// The hand pushed a part it does not hold harder than the cell allows (a finger
        /// landing on the part, physics): the arm stopped there and faults, as a robot's
        /// collision detection stops it. Needs a reset.
        HandCollision = 24,
        /// The gripper reported a fault (the state's `gripper_fault` names the code), or
        /// its activation did not complete: the arm holds; a reset re-activates it.
        GripperFault = 25,
        /// The gripper gave no valid answer within `[gripper.robotiq] timeout_ms`: the
        /// arm holds; a reset re-activates it once it answers again.
        GripperSilent = 26,
        /// The plan's motion ended but the arm did not settle within the goal tolerances
        /// and the stopped-velocity threshold in `executor.goal_time_s` (the state's
        /// `abort_joint` and `abort_error` name the joint and how far off it was).
        GoalToleranceViolated = 27,
        /// The request's planning took longer than `planner.plan_timeout_s`.
        PlanTimeout = 28,
        /// The request was cancelled by its client or an operator (`cell cancel`).
        Cancelled = 29,
        /// The plan was replaced by another from a time on its clock (the planner's
        /// replacement segment): the arm went on with the new plan.
        Replaced = 30,
    }
}

wire_enum! {
    /// What the gripper does at a waypoint.
    GripperCommand, "gripper command" {
        /// Keep the current jaw command.
        Keep = 0,
        /// Open to `gripper_width_m`.
        Open = 1,
        /// Close until the jaws meet the part or reach `gripper_width_m`.
        Close = 2,
    }
}

wire_enum! {
    /// The executor's answer to a segment.
    AckStatus, "ack status" {
        Accepted = 1,
        Rejected = 2,
    }
}

wire_enum! {
    /// Why a segment was rejected.
    RejectReason, "reject reason" {
        None = 0,
        /// Codes or counts that do not decode.
        Malformed = 1,
        NonFinite = 2,
        JointLimit = 3,
        VelocityLimit = 4,
        TimeNotMonotonic = 5,
        Discontinuous = 6,
        Capacity = 7,
        GripperCommand = 8,
        /// The executor is stopping, holding or faulted and takes no motion.
        NotReady = 9,
        /// Segment index does not follow the previous one of the plan.
        OutOfSequence = 10,
        /// The motion between waypoints accelerates faster than a joint's limit.
        AccelerationLimit = 11,
        /// The segment lasts too long or two waypoints are too close in time.
        Timing = 12,
        /// A gripper width outside 0 … stroke.
        GripperWidth = 13,
        /// Flag bits this executor does not know.
        UnknownFlags = 14,
        /// A part pose outside the cell (beyond the robot's reach).
        PartPose = 15,
        /// A bridge could not deliver the segment: the link to the arm's host is down.
        LinkLost = 16,
        /// A replacement that cannot be made: the plan it names is not running, its time
        /// has passed or has not been streamed yet, or another replacement is pending.
        Replacement = 17,
        /// The motion between waypoints changes its acceleration faster than a joint's
        /// jerk limit.
        JerkLimit = 18,
    }
}

wire_enum! {
    /// What the executor is doing.
    ExecutorMode, "executor mode" {
        /// At rest, ready for a segment.
        Idle = 0,
        /// Following accepted segments.
        Executing = 1,
        /// Decelerating to a stop (command or underrun).
        Stopping = 2,
        /// Stopped and holding position; `resume` or `reset` leaves it.
        Holding = 3,
        /// Path tolerance violated or an invalid measurement; holding until `reset`.
        Fault = 4,
    }
}

wire_enum! {
    /// Operator commands to an executor.
    CommandKind, "executor command" {
        /// Controlled deceleration to a stop, then hold; queued motion is dropped.
        Stop = 1,
        /// Pause: decelerate and hold, keeping queued motion.
        Hold = 2,
        /// Continue queued motion after a hold.
        Resume = 3,
        /// Clear a fault and queued motion; back to idle at the current position.
        Reset = 4,
        /// Set the speed override (`ExecutorCommand::speed_fraction`, 0 … 1): the
        /// trajectory clock runs at that fraction; 0 holds on the path.
        Speed = 5,
    }
}

wire_enum! {
    /// Who sent an executor command. An operator's stop keeps the arm stopped until the
    /// operator resumes or resets it; a stop the cell's own software sent (the planner
    /// ending a plan, the launcher, a bridge that lost its link) may be reset by the
    /// planner to go on with the next task. The arm host's bridge marks what it carries
    /// from the planner's host as remote: a stop the operator gave on the arm's own host
    /// is lifted only from there.
    CommandOrigin, "command origin" {
        Operator = 0,
        Cell = 1,
        /// An operator's command from the planner's host, carried by the bridge.
        RemoteOperator = 2,
        /// The cell's own command from the planner's host, carried by the bridge.
        RemoteCell = 3,
    }
}

wire_enum! {
    /// Where a task submitted to a running cell (`<root>/tasks`) stands: what one
    /// `TaskUpdate` says.
    TaskStage, "task stage" {
        /// Taken into the cell's queue (it runs after the tasks before it).
        Queued = 0,
        /// Not taken: the update's text says why. The last update of the submission.
        Refused = 1,
        /// The planner's news of it: the update's event (planned, executing, …).
        Event = 2,
        /// Aborted and run again from where its part is (`[tasks] retries`).
        Retrying = 3,
        /// Ended; `success` says whether it reached its goal within the cell's
        /// tolerances, the text what the summary says of it. The last update.
        Settled = 4,
    }
}

wire_enum! {
    /// What `cell cancel TASK` did.
    CancelOutcome, "cancel outcome" {
        /// No such task in this run (nothing changed).
        Unknown = 0,
        /// The task had not started: it is removed from the queue.
        Dequeued = 1,
        /// The task was running: it is given up and its arm stops on its path.
        Stopped = 2,
        /// The task had already ended (nothing changed).
        Finished = 3,
    }
}

wire_enum! {
    /// What the cell knows of an arm's part (`JointState::part_status`), as its simulated
    /// world (the physics, or the exact hand) has it.
    PartStatus, "part status" {
        /// No part in the scene: no task has placed one yet.
        Absent = 0,
        /// Not held, and lying still for the physics' rest time.
        Resting = 1,
        /// Not held and still moving: falling, sliding or settling.
        Moving = 2,
        /// Held by the jaws.
        Held = 3,
    }
}

wire_enum! {
    /// Where a placement request's part starts (`PlacementRequest::start_from`).
    StartFrom, "start source" {
        /// At the request's `start` pose: the task brings a new part into the scene.
        Request = 0,
        /// Where the arm's previous task left it, as the cell's world state has it; the
        /// request's `start` is ignored.
        World = 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_round_trips_and_unknown_codes_fail() {
        for mode in ExecutorMode::ALL {
            assert_eq!(ExecutorMode::try_from(mode.code()), Ok(*mode));
        }
        assert_eq!(
            ExecutorMode::try_from(77),
            Err(UnknownCode {
                what: "executor mode",
                code: 77
            })
        );
        assert!(PlanEventKind::Done.is_terminal());
        assert!(!PlanEventKind::Executing.is_terminal());
    }
}
