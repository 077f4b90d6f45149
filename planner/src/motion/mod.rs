//! Joint motion for a found regrasp sequence (DESIGN §6.7).
//!
//! - [`generate_motion`]: for every transfer, transit (hand open) → straight approach →
//!   close → straight lift → transfer (part held) → straight put-down → open → straight
//!   retreat, and a final transit home. Each move is a joint-space path checked for
//!   collision ([`path`]) at steps no point of the robot, hand or part moves more than
//!   the configured collision step (2 mm: finer than the 6 mm pin), then timed within
//!   the joint speed and acceleration limits ([`timing`]).
//! - [`MotionPlan::waypoints`]: the timed waypoints with gripper commands, the stream the
//!   executor runs.

pub mod path;
pub mod put_down;
pub mod timing;

use cell_ipc::GripperCommand;
use nalgebra::Isometry3;

use crate::cell::CellModel;
use crate::collision::{CollisionWorld, Hit};
use crate::graph::RegraspPlan;
use crate::graph::{GRASP_CLEARANCE_M, PartPlan};
use crate::kinematics::Joints;
pub use path::{LineFailure, MoveBuilder, MoveContext, PartState};
pub use put_down::{Hold, PutDown, put_down};
pub use timing::TimedWaypoint;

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

/// Motion for `plan`, starting at `start` (usually the home pose) and ending at home. A
/// start from which the first transit is blocked (the hand left at the part by an aborted
/// task) first backs off along the hand's axis.
pub fn generate_motion(
    plan: &RegraspPlan,
    part: &PartPlan,
    cell: &CellModel,
    world: &CollisionWorld,
    start: &Joints,
) -> Result<MotionPlan, MotionFailure> {
    let builder = path::MoveBuilder::new(&part.object.solid, cell, world);
    let mut moves = Vec::new();
    let mut q = *start;
    let mut opening = cell.gripper.stroke_m();
    for (k, transfer) in plan.transfers.iter().enumerate() {
        let grasp = &part.grasps[transfer.grasp];
        let (from, to) = (&plan.path[k].world, &plan.path[k + 1].world);
        let open = (grasp.width_m + 2.0 * GRASP_CLEARANCE_M).min(cell.gripper.stroke_m());
        let resting = |at: &Isometry3<f64>| MoveContext {
            part: PartState::Resting(*at),
            opening_m: open,
        };
        let carried = MoveContext {
            part: PartState::Carried(grasp.flange_in_object(&cell.gripper).inverse()),
            opening_m: grasp.width_m,
        };
        let fail = |kind| {
            move |hit| MotionFailure::Blocked {
                transfer: k,
                kind,
                hit,
            }
        };

        let direct = builder.joint_move(&q, &transfer.pick.retreat, &resting(from));
        let transit = match direct {
            Ok(path) => path,
            // Only the first move can start next to the part (where an aborted task left
            // the hand): back off along the hand's axis first, then go.
            Err(hit) if k == 0 => {
                let away = builder
                    .back_off(&q, &resting(from))
                    .map_err(|_| fail(MoveKind::Transit)(hit.clone()))?;
                let clear = *away.last().unwrap_or(&q);
                let path = builder
                    .joint_move(&clear, &transfer.pick.retreat, &resting(from))
                    .map_err(|_| fail(MoveKind::Transit)(hit))?;
                moves.push(builder.timed(MoveKind::Retreat, k, away, resting(from), None));
                path
            }
            Err(hit) => return Err(fail(MoveKind::Transit)(hit)),
        };
        moves.push(builder.timed(
            MoveKind::Transit,
            k,
            transit,
            resting(from),
            Some((GripperCommand::Open, open)),
        ));
        let line = |from: &Joints, to: &Joints, context: &MoveContext, kind| {
            builder
                .straight(from, to, context)
                .map_err(|failure| MotionFailure::Line {
                    transfer: k,
                    kind,
                    failure,
                })
        };
        let approach = line(
            &transfer.pick.retreat,
            &transfer.pick.grasp,
            &resting(from),
            MoveKind::Approach,
        )?;
        moves.push(builder.timed(MoveKind::Approach, k, approach, resting(from), None));
        moves.push(builder.dwell(
            MoveKind::Close,
            k,
            &transfer.pick.grasp,
            carried.clone(),
            GripperCommand::Close,
            grasp.width_m,
            open - grasp.width_m,
        ));
        let lift = line(
            &transfer.pick.grasp,
            &transfer.pick.lift,
            &carried,
            MoveKind::Lift,
        )?;
        moves.push(builder.timed(MoveKind::Lift, k, lift, carried.clone(), None));
        let carry = builder
            .joint_move(&transfer.pick.lift, &transfer.place.lift, &carried)
            .map_err(fail(MoveKind::Transfer))?;
        moves.push(builder.timed(MoveKind::Transfer, k, carry, carried.clone(), None));
        let down = line(
            &transfer.place.lift,
            &transfer.place.grasp,
            &carried,
            MoveKind::Place,
        )?;
        moves.push(builder.timed(MoveKind::Place, k, down, carried.clone(), None));
        moves.push(builder.dwell(
            MoveKind::Release,
            k,
            &transfer.place.grasp,
            resting(to),
            GripperCommand::Open,
            open,
            open - grasp.width_m,
        ));
        let back = line(
            &transfer.place.grasp,
            &transfer.place.retreat,
            &resting(to),
            MoveKind::Retreat,
        )?;
        moves.push(builder.timed(MoveKind::Retreat, k, back, resting(to), None));
        q = transfer.place.retreat;
        opening = open;
    }
    let n = plan.transfers.len();
    let last = &plan.path[n].world;
    let context = MoveContext {
        part: PartState::Resting(*last),
        opening_m: opening,
    };
    // Home, wherever it started: a plan that began where an aborted task stopped the arm
    // (next to where a later task may put its part) leaves the arm out of the way.
    let home = builder
        .joint_move(&q, &cell.home, &context)
        .map_err(|hit| MotionFailure::Blocked {
            transfer: n,
            kind: MoveKind::Transit,
            hit,
        })?;
    moves.push(builder.timed(MoveKind::Transit, n, home, context, None));
    Ok(MotionPlan { moves })
}

#[cfg(test)]
mod tests;

impl MotionFailure {
    /// The transfer whose motion failed (the transfer count for the final move home).
    pub fn transfer(&self) -> usize {
        match self {
            MotionFailure::Line { transfer, .. } | MotionFailure::Blocked { transfer, .. } => {
                *transfer
            }
        }
    }
}
