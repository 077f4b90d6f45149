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
mod tests;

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
