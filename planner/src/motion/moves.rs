//! What a motion is made of: its [`Move`]s (each of a [`MoveKind`], a timed joint path
//! with gripper commands), the [`MotionPlan`] of a whole sequence and the
//! [`MotionFailure`] of one that could not be made. A leaf of `motion`: [`super::path`]
//! builds moves, [`super::generate_motion`] and [`super::put_down`] put them together.

use cell_ipc::GripperCommand;
use nalgebra::Isometry3;

use super::timing::TimedWaypoint;
use crate::collision::Hit;
use crate::kinematics::Joints;

/// Where the part is during a move.
#[derive(Debug, Clone, PartialEq)]
pub enum PartState {
    /// Resting at this world pose.
    Resting(Isometry3<f64>),
    /// Held: the part's pose in the flange frame.
    Carried(Isometry3<f64>),
}

/// The part and the jaw opening during a move.
#[derive(Debug, Clone, PartialEq)]
pub struct MoveContext {
    pub part: PartState,
    pub opening_m: f64,
}

/// Why a straight-line move is impossible.
#[derive(Debug, Clone, PartialEq)]
pub enum LineFailure {
    /// A point of the line has no IK solution within the limits.
    Unreachable,
    /// The IK solution jumps to another branch (a singularity on the way).
    Discontinuous,
    Blocked(Hit),
}

/// What a move does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MoveKind {
    /// Empty hand to the next pre-grasp pose (or home).
    Transit,
    /// Straight along the approach axis to the grasp.
    Approach,
    /// Close the jaws on the part.
    Close,
    /// Straight up with the part.
    Lift,
    /// Joint move with the part held.
    Transfer,
    /// Straight down to the placement.
    Place,
    /// Open the jaws.
    Release,
    /// Straight back along the approach axis.
    Retreat,
}

impl MoveKind {
    pub fn name(self) -> &'static str {
        match self {
            MoveKind::Transit => "transit",
            MoveKind::Approach => "approach",
            MoveKind::Close => "close",
            MoveKind::Lift => "lift",
            MoveKind::Transfer => "transfer",
            MoveKind::Place => "place",
            MoveKind::Release => "release",
            MoveKind::Retreat => "retreat",
        }
    }
}

/// One move: a collision-checked joint path and its timed waypoints.
#[derive(Debug, Clone)]
pub struct Move {
    pub kind: MoveKind,
    /// Which transfer it belongs to (the final transit home has the transfer count).
    pub transfer: usize,
    pub path: Vec<Joints>,
    pub context: MoveContext,
    /// Times are from the start of this move.
    pub waypoints: Vec<TimedWaypoint>,
}

/// Why motion could not be produced.
#[derive(Debug, Clone, PartialEq)]
pub enum MotionFailure {
    /// A straight-line move is impossible at full resolution.
    Line {
        transfer: usize,
        kind: MoveKind,
        failure: LineFailure,
    },
    /// A move is blocked, even through the raised via point.
    Blocked {
        transfer: usize,
        kind: MoveKind,
        hit: Hit,
    },
    /// A move the in-flight repair tests' hook (`CELL_TEST_BLOCK_MOVE`) reported blocked:
    /// the request's `number`th move, checked and free, never handed out.
    Injected {
        transfer: usize,
        kind: MoveKind,
        number: usize,
    },
}

impl std::fmt::Display for MotionFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MotionFailure::Line {
                transfer,
                kind,
                failure,
            } => {
                write!(
                    f,
                    "transfer {transfer}: the {} line is impossible ({failure:?})",
                    kind.name()
                )
            }
            MotionFailure::Blocked {
                transfer,
                kind,
                hit,
            } => write!(
                f,
                "transfer {transfer}: {} move blocked ({hit:?})",
                kind.name()
            ),
            MotionFailure::Injected {
                transfer,
                kind,
                number,
            } => write!(
                f,
                "transfer {transfer}: {} move (move {number}) blocked by the test hook CELL_TEST_BLOCK_MOVE",
                kind.name()
            ),
        }
    }
}

/// The motion of a whole sequence.
#[derive(Debug, Clone)]
pub struct MotionPlan {
    pub moves: Vec<Move>,
}

impl MotionPlan {
    /// Total duration (s).
    pub fn duration_s(&self) -> f64 {
        self.moves
            .iter()
            .filter_map(|m| m.waypoints.last())
            .map(|w| w.time_s)
            .sum()
    }

    /// Every waypoint of every move on one clock from the start, with each move's first
    /// waypoint dropped after the first move (it repeats the previous move's last).
    pub fn waypoints(&self) -> Vec<TimedWaypoint> {
        let mut out: Vec<TimedWaypoint> = Vec::new();
        let mut offset = 0.0;
        for m in &self.moves {
            let skip = usize::from(!out.is_empty());
            for w in m.waypoints.iter().skip(skip) {
                let mut w = *w;
                w.time_s += offset;
                out.push(w);
            }
            // A command on a skipped first waypoint moves to the previous last one.
            if skip == 1
                && let (Some(first), Some(last)) = (
                    m.waypoints.first(),
                    out.len().checked_sub(m.waypoints.len()),
                )
                && first.gripper != GripperCommand::Keep
            {
                out[last].gripper = first.gripper;
                out[last].gripper_width_m = first.gripper_width_m;
            }
            offset += m.waypoints.last().map_or(0.0, |w| w.time_s);
        }
        out
    }
}

impl MotionFailure {
    /// The transfer whose motion failed (the transfer count for the final move home).
    pub fn transfer(&self) -> usize {
        match self {
            MotionFailure::Line { transfer, .. }
            | MotionFailure::Blocked { transfer, .. }
            | MotionFailure::Injected { transfer, .. } => *transfer,
        }
    }
}
