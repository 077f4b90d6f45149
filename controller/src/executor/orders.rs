//! What the control logic is told and what it says: an operator's [`Order`], the
//! [`CommandRefusal`] of one it does not take, and the [`ExecutorStatus`] the state
//! message is made of. [`super::server`] turns messages into orders;
//! [`super::Executor::apply`] carries them out.

use cell_ipc::{CommandKind, CommandOrigin, ExecutorMode, FailureReason};

/// An operator's command, as the control logic takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Order {
    /// An operator's stop on the arm's own host: the arm stays stopped until the operator
    /// resumes or resets it there.
    Stop,
    /// An operator's stop from the planner's host (over the bridge): lifted from either.
    RemoteStop,
    /// A stop the cell's own software sent: the planner may reset the arm to go on.
    CellStop,
    Hold,
    Resume,
    /// A resume from the planner's host: refused while the arm's own host has it stopped.
    RemoteResume,
    Reset,
    /// A reset from the planner's host: refused while the arm's own host has it stopped.
    RemoteReset,
    /// The speed override: the clock's rate, 0 … 1 (clamped).
    Speed(f64),
}

impl Order {
    /// The order a validated command message carries.
    pub fn of(kind: CommandKind, origin: CommandOrigin, speed_fraction: f64) -> Self {
        let remote = matches!(
            origin,
            CommandOrigin::RemoteOperator | CommandOrigin::RemoteCell
        );
        match kind {
            CommandKind::Stop
                if matches!(origin, CommandOrigin::Cell | CommandOrigin::RemoteCell) =>
            {
                Order::CellStop
            }
            CommandKind::Stop if remote => Order::RemoteStop,
            CommandKind::Stop => Order::Stop,
            CommandKind::Hold => Order::Hold,
            CommandKind::Resume if remote => Order::RemoteResume,
            CommandKind::Resume => Order::Resume,
            CommandKind::Reset if remote => Order::RemoteReset,
            CommandKind::Reset => Order::Reset,
            CommandKind::Speed => Order::Speed(speed_fraction),
        }
    }

    /// A stop of any origin.
    pub fn is_stop(self) -> bool {
        matches!(self, Order::Stop | Order::RemoteStop | Order::CellStop)
    }

    /// A reset of any origin.
    pub fn is_reset(self) -> bool {
        matches!(self, Order::Reset | Order::RemoteReset)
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
    /// Resume or reset from the planner's host while the arm's own host's operator has it
    /// stopped.
    StoppedOnItsHost,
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
            CommandRefusal::StoppedOnItsHost => write!(
                f,
                "the operator stopped this arm on its own host: resume or reset it there"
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
