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

mod blend;
mod jerk;
mod moves;
#[cfg(test)]
mod optimality;
pub mod path;
pub mod put_down;
pub mod spline;
mod timed;
pub mod timing;
pub mod topp;
pub mod topp_reference;

use cell_ipc::GripperCommand;
use nalgebra::Isometry3;

use crate::cell::CellModel;
use crate::collision::CollisionWorld;
use crate::graph::RegraspPlan;
use crate::graph::{GRASP_CLEARANCE_M, PartPlan};
use crate::kinematics::Joints;
pub use moves::{LineFailure, MotionFailure, MotionPlan, Move, MoveContext, MoveKind, PartState};
pub use path::MoveBuilder;
pub use put_down::{Hold, PutDown, put_down};
pub use timing::TimedWaypoint;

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
    let mut cursor = MotionCursor::new(start, cell);
    let mut moves = Vec::new();
    while let Some(piece) = cursor.next_piece(plan, part, cell, world) {
        moves.extend(piece?);
    }
    Ok(MotionPlan { moves })
}

/// What a plan's motion is planned in, in order: each transfer's transit (the empty hand
/// to its pre-grasp pose, the part resting where the last transfer left it), then its
/// handling (approach, close, lift, transfer, place, release, retreat), and last the
/// transit home (the transit of the transfer count). A piece that fails leaves the part resting at the transfer's start
/// placement with the arm at the end of the piece before, which is where a plan streamed a
/// piece at a time is repaired from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Piece {
    Transit(usize),
    Handling(usize),
    Done,
}

/// A plan's motion planned one [`Piece`] at a time, from where the last one ended.
#[derive(Debug, Clone)]
pub struct MotionCursor {
    pub next: Piece,
    /// Where the arm is when the next piece starts.
    pub q: Joints,
    /// The jaw opening the next piece starts with.
    opening_m: f64,
    /// The next transit is the first from a start the cursor did not plan (the request's,
    /// or a repair's): it may begin next to the part and back off first.
    fresh: bool,
}

impl MotionCursor {
    /// Before the first transfer, with the arm at `start` and the jaws fully open.
    pub fn new(start: &Joints, cell: &CellModel) -> Self {
        Self {
            next: Piece::Transit(0),
            q: *start,
            opening_m: cell.gripper.stroke_m(),
            fresh: true,
        }
    }

    /// Goes on with transfer `k`'s transit, from where the arm is now (a plan spliced
    /// there by a repair).
    pub fn resume_at(&mut self, k: usize) {
        self.next = Piece::Transit(k);
        self.fresh = true;
    }

    /// The next piece's moves, checked and timed, or why they cannot be; `None` once home
    /// is planned. A failed piece leaves the cursor where it was.
    pub fn next_piece(
        &mut self,
        plan: &RegraspPlan,
        part: &PartPlan,
        cell: &CellModel,
        world: &CollisionWorld,
    ) -> Option<Result<Vec<Move>, MotionFailure>> {
        let builder = path::MoveBuilder::new(&part.object.solid, cell, world);
        let n = plan.transfers.len();
        let (piece, after) = match self.next {
            Piece::Done => return None,
            Piece::Transit(k) if k >= n => (self.home(&builder, plan, cell), Piece::Done),
            Piece::Transit(k) => (self.transit(&builder, plan, part, k), Piece::Handling(k)),
            Piece::Handling(k) => (
                self.handling(&builder, plan, part, k),
                Piece::Transit(k + 1),
            ),
        };
        if piece.is_ok() {
            if let Some(end) = piece.as_ref().ok().and_then(|m| m.last()) {
                self.q = *end.path.last().unwrap_or(&self.q);
                self.opening_m = end.context.opening_m;
            }
            if matches!(self.next, Piece::Transit(_)) {
                self.fresh = false;
            }
            self.next = after;
        }
        Some(piece)
    }

    fn transit(
        &self,
        builder: &MoveBuilder,
        plan: &RegraspPlan,
        part: &PartPlan,
        k: usize,
    ) -> Result<Vec<Move>, MotionFailure> {
        let transfer = &plan.transfers[k];
        let grasp = &part.grasps[transfer.grasp];
        let resting = resting(&plan.path[k].world, open_for(grasp.width_m, builder));
        let blocked = |hit| MotionFailure::Blocked {
            transfer: k,
            kind: MoveKind::Transit,
            hit,
        };
        let q = self.q;
        let mut moves = Vec::new();
        let transit = match builder.joint_move(&q, &transfer.pick.retreat, &resting) {
            Ok(path) => path,
            // Only a transit from a start the cursor did not plan can begin next to the
            // part (where an aborted task left the hand): back off along the hand's axis
            // first, then go.
            Err(hit) if self.fresh => {
                let away = builder
                    .back_off(&q, &resting)
                    .map_err(|_| blocked(hit.clone()))?;
                let clear = *away.last().unwrap_or(&q);
                let path = builder
                    .joint_move(&clear, &transfer.pick.retreat, &resting)
                    .map_err(|_| blocked(hit))?;
                moves.push(builder.timed(MoveKind::Retreat, k, away, resting.clone(), None));
                path
            }
            Err(hit) => return Err(blocked(hit)),
        };
        let open = resting.opening_m;
        moves.push(builder.timed(
            MoveKind::Transit,
            k,
            transit,
            resting,
            Some((GripperCommand::Open, open)),
        ));
        Ok(moves)
    }

    fn handling(
        &self,
        builder: &MoveBuilder,
        plan: &RegraspPlan,
        part: &PartPlan,
        k: usize,
    ) -> Result<Vec<Move>, MotionFailure> {
        let transfer = &plan.transfers[k];
        let grasp = &part.grasps[transfer.grasp];
        let (from, to) = (&plan.path[k].world, &plan.path[k + 1].world);
        let open = open_for(grasp.width_m, builder);
        let resting = |at: &Isometry3<f64>| resting(at, open);
        let gripper = &builder.cell().gripper;
        let carried = MoveContext {
            part: PartState::Carried(grasp.flange_in_object(gripper).inverse()),
            opening_m: grasp.width_m,
        };
        let line = |from: &Joints, to: &Joints, context: &MoveContext, kind| {
            builder
                .straight(from, to, context)
                .map_err(|failure| MotionFailure::Line {
                    transfer: k,
                    kind,
                    failure,
                })
        };
        let (pick, place) = (&transfer.pick, &transfer.place);
        let mut moves = Vec::new();
        let approach = line(
            &pick.retreat,
            &pick.grasp,
            &resting(from),
            MoveKind::Approach,
        )?;
        moves.push(builder.timed(MoveKind::Approach, k, approach, resting(from), None));
        moves.push(builder.dwell(
            MoveKind::Close,
            k,
            &pick.grasp,
            carried.clone(),
            GripperCommand::Close,
            grasp.width_m,
            open - grasp.width_m,
        ));
        let lift = line(&pick.grasp, &pick.lift, &carried, MoveKind::Lift)?;
        moves.push(builder.timed(MoveKind::Lift, k, lift, carried.clone(), None));
        let carry = builder
            .joint_move(&pick.lift, &place.lift, &carried)
            .map_err(|hit| MotionFailure::Blocked {
                transfer: k,
                kind: MoveKind::Transfer,
                hit,
            })?;
        moves.push(builder.timed(MoveKind::Transfer, k, carry, carried.clone(), None));
        let down = line(&place.lift, &place.grasp, &carried, MoveKind::Place)?;
        moves.push(builder.timed(MoveKind::Place, k, down, carried.clone(), None));
        moves.push(builder.dwell(
            MoveKind::Release,
            k,
            &place.grasp,
            resting(to),
            GripperCommand::Open,
            open,
            open - grasp.width_m,
        ));
        let back = line(
            &place.grasp,
            &place.retreat,
            &resting(to),
            MoveKind::Retreat,
        )?;
        moves.push(builder.timed(MoveKind::Retreat, k, back, resting(to), None));
        Ok(moves)
    }

    /// Home, wherever it started: a plan that began where an aborted task stopped the arm
    /// (next to where a later task may put its part) leaves the arm out of the way.
    fn home(
        &self,
        builder: &MoveBuilder,
        plan: &RegraspPlan,
        cell: &CellModel,
    ) -> Result<Vec<Move>, MotionFailure> {
        let n = plan.transfers.len();
        let context = resting(&plan.path[n].world, self.opening_m);
        let home = builder
            .joint_move(&self.q, &cell.home, &context)
            .map_err(|hit| MotionFailure::Blocked {
                transfer: n,
                kind: MoveKind::Transit,
                hit,
            })?;
        Ok(vec![builder.timed(
            MoveKind::Transit,
            n,
            home,
            context,
            None,
        )])
    }
}

/// The part resting at `at`, the jaws open by `opening_m`.
fn resting(at: &Isometry3<f64>, opening_m: f64) -> MoveContext {
    MoveContext {
        part: PartState::Resting(*at),
        opening_m,
    }
}

/// The jaw opening that clears a grasp of `width_m` on both sides, within the stroke.
fn open_for(width_m: f64, builder: &MoveBuilder) -> f64 {
    let stroke = builder.cell().gripper.stroke_m();
    (width_m + 2.0 * GRASP_CLEARANCE_M).min(stroke)
}

#[cfg(test)]
mod sweep_tests;
#[cfg(test)]
mod tests;
