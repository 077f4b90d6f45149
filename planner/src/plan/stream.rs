//! A request's motion planned a piece at a time, ahead of the arm (what the planner
//! service streams, #23): the sequence is searched, its first transit planned and handed
//! out, and each later piece ([`crate::motion::Piece`]) planned from where the one before
//! ends. A piece that cannot be planned is repaired in flight: its transfer is banned and
//! the sequence searched again from the placement the part rests in by then, with the arm
//! where the handed-out motion leaves it, and the new sequence spliced in there. Every
//! move handed out was checked; nothing after a failed piece is handed out until a repair
//! replaces it.

use std::sync::Arc;
use std::time::Instant;

use super::planner::{MOTION_RETRIES, PlanReport, Rejections, RequestPlanner, RequestTimings};
use super::{NodeKey, PlanFailure, PlanRequest, RegraspPlan, Search, TablePose, plan_sequence};
use crate::cell::CellModel;
use crate::graph::{Node, NodeRole, PartPlan};
use crate::kinematics::Joints;
use crate::motion::{MotionCursor, MotionFailure, MotionPlan, Move};
use crate::object::ObjectError;

/// The environment variable of the in-flight repair tests' hook: `N` reports the request's
/// Nth move (counting from 1, in the order they are handed out) blocked once, `N+` every
/// move from the Nth on, repairs' included. Never set in operation.
pub const BLOCK_MOVE_ENV: &str = "CELL_TEST_BLOCK_MOVE";

/// The test hook [`BLOCK_MOVE_ENV`] sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlockMoves {
    /// The first move reported blocked (1: the first).
    pub from: usize,
    /// Every move from `from` on, or only that one.
    pub every: bool,
}

impl BlockMoves {
    /// The hook as the environment sets it; `Err` names a value that is not `N` or `N+`.
    pub fn from_env() -> Result<Option<Self>, String> {
        match std::env::var(BLOCK_MOVE_ENV) {
            Ok(text) => Self::parse(&text).map(Some),
            Err(_) => Ok(None),
        }
    }

    pub fn parse(text: &str) -> Result<Self, String> {
        let (number, every) = match text.strip_suffix('+') {
            Some(number) => (number, true),
            None => (text, false),
        };
        match number.trim().parse::<usize>() {
            Ok(from) if from >= 1 => Ok(Self { from, every }),
            _ => Err(format!(
                "{BLOCK_MOVE_ENV}=`{text}`: give a move number from 1 (`3`: the third move once, `3+`: every move from the third)"
            )),
        }
    }
}

/// Why a streamed request's motion ends short of the goal.
#[derive(Debug, Clone, PartialEq)]
pub enum StreamFailure {
    /// A piece failed and no more transfers may be banned (or the failed piece is the
    /// transit home, which no other sequence avoids).
    Motion(MotionFailure),
    /// A piece failed, and the search from where the part rests found no sequence.
    Repair {
        failure: MotionFailure,
        search: PlanFailure,
    },
}

impl std::fmt::Display for StreamFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StreamFailure::Motion(failure) => {
                write!(f, "{failure}; no transfer left to ban")
            }
            StreamFailure::Repair { failure, search } => write!(
                f,
                "{failure}; the search from where the part rests: {search}"
            ),
        }
    }
}

/// A repair made in flight: the transfer whose piece failed, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Repair {
    pub transfer: usize,
    pub failure: MotionFailure,
}

/// One request's plan, its motion handed out a piece at a time.
pub struct MotionStream {
    part: Arc<PartPlan>,
    /// The request, with its planar intermediate spot fixed, so a search from a later
    /// placement builds the same intermediate nodes.
    request: PlanRequest,
    search: Search,
    /// The sequence: what was handed out of it, and what is planned next (spliced at the
    /// failed transfer by each repair).
    pub plan: RegraspPlan,
    cursor: MotionCursor,
    /// Every move handed out, in order.
    pub moves: Vec<Move>,
    bans: Vec<(Node, Node, usize, MotionFailure)>,
    pub repairs: Vec<Repair>,
    block: Option<BlockMoves>,
    /// The one-off block fired.
    blocked: bool,
    began: Instant,
    precompute_ms: f64,
    timeout: Option<std::time::Duration>,
}

impl RequestPlanner {
    /// `request`'s sequence and the first piece of its motion from `start` (with the
    /// banned-transfer retry of [`Self::plan`] while nothing is handed out yet), or the
    /// report of why there is none.
    pub fn stream(
        &mut self,
        object: &str,
        scale: f64,
        request: &PlanRequest,
        start: &Joints,
        block: Option<BlockMoves>,
    ) -> Result<Result<(MotionStream, Vec<Move>), PlanReport>, ObjectError> {
        let began = Instant::now();
        let (part, precompute_ms) = self.part(object, scale)?;
        let offset = self.cell.params.intermediate_offset_m;
        let request = PlanRequest {
            planar_spot_xy: Some(
                request
                    .planar_spot_xy
                    .unwrap_or([request.start.x_m + offset[0], request.start.y_m + offset[1]]),
            ),
            ..*request
        };
        let mut search = Search {
            deadline: self.plan_timeout.map(|limit| began + limit),
            ..Search::default()
        };
        let plan = plan_sequence(&part, &self.cell, &self.cell.world, &request, &mut search);
        let mut stream = MotionStream {
            part,
            request,
            search,
            plan: RegraspPlan {
                path: Vec::new(),
                transfers: Vec::new(),
                stats: Default::default(),
            },
            cursor: MotionCursor::new(start, &self.cell),
            moves: Vec::new(),
            bans: Vec::new(),
            repairs: Vec::new(),
            block,
            blocked: false,
            began,
            precompute_ms,
            timeout: self.plan_timeout,
        };
        let plan = match plan.map_err(|e| bounded(e, self.plan_timeout)) {
            Ok(plan) => plan,
            Err(e) => return Ok(Err(stream.report(Err(e), None))),
        };
        stream.plan = plan;
        let first = match stream.next(&self.cell) {
            Some(Ok(moves)) => moves,
            failed => {
                // Nothing was handed out: the request fails as an unplanned one does.
                let (plan, motion) = match failed {
                    Some(Err(StreamFailure::Repair { search, .. })) => (Err(search), None),
                    Some(Err(StreamFailure::Motion(f))) => (Ok(stream.plan.clone()), Some(Err(f))),
                    _ => (Ok(stream.plan.clone()), None),
                };
                return Ok(Err(stream.report(plan, motion)));
            }
        };
        // The repairs so far re-planned before anything moved, as the retry of a whole
        // plan does: not in flight.
        stream.repairs.clear();
        Ok(Ok((stream, first)))
    }
}

/// A search's timeout with the request's bound `limit` in it (the search knows none).
fn bounded(failure: PlanFailure, limit: Option<std::time::Duration>) -> PlanFailure {
    match failure {
        PlanFailure::Timeout { .. } => PlanFailure::Timeout {
            limit_s: limit.map_or(0.0, |d| d.as_secs_f64()),
        },
        other => other,
    }
}

impl MotionStream {
    /// The next piece's moves, checked, after any repair its failure needed; `None` once
    /// the motion home is handed out.
    pub fn next(&mut self, cell: &CellModel) -> Option<Result<Vec<Move>, StreamFailure>> {
        loop {
            let before = self.cursor.clone();
            let piece = self
                .cursor
                .next_piece(&self.plan, &self.part, cell, &cell.world)?;
            let piece = piece.and_then(|moves| match self.hook(&moves) {
                Some(failure) => {
                    self.cursor = before;
                    Err(failure)
                }
                None => Ok(moves),
            });
            let failure = match piece {
                Ok(moves) => {
                    self.moves.extend(moves.iter().cloned());
                    return Some(Ok(moves));
                }
                Err(failure) => failure,
            };
            if let Err(e) = self.repair(cell, failure) {
                return Some(Err(e));
            }
        }
    }

    /// The failure [`BlockMoves`] makes of `moves` (the next piece), if any.
    fn hook(&mut self, moves: &[Move]) -> Option<MotionFailure> {
        let block = self.block?;
        if self.blocked && !block.every {
            return None;
        }
        let first = self.moves.len() + 1;
        let at = block.from.max(first) - first;
        let m = moves.get(at)?;
        self.blocked = true;
        Some(MotionFailure::Injected {
            transfer: m.transfer,
            kind: m.kind,
            number: first + at,
        })
    }

    /// Bans the transfer whose piece failed with `failure` and searches again from its
    /// start placement, with the arm where the handed-out moves end; the new sequence
    /// replaces the old one from there.
    fn repair(&mut self, cell: &CellModel, failure: MotionFailure) -> Result<(), StreamFailure> {
        let k = failure.transfer();
        if k >= self.plan.transfers.len() || self.bans.len() >= MOTION_RETRIES {
            return Err(StreamFailure::Motion(failure));
        }
        let (from, to) = (self.plan.path[k].clone(), self.plan.path[k + 1].clone());
        let grasp = self.plan.transfers[k].grasp;
        self.bans
            .push((from.clone(), to.clone(), grasp, failure.clone()));
        self.search
            .banned
            .insert((NodeKey::of(&from), NodeKey::of(&to), grasp));
        let request = PlanRequest {
            start: TablePose::at(&from),
            start_kind: from.kind,
            ..self.request
        };
        self.search.deadline = self.timeout.map(|limit| Instant::now() + limit);
        let found = plan_sequence(&self.part, cell, &cell.world, &request, &mut self.search);
        let mut found = found.map_err(|search| StreamFailure::Repair {
            failure: failure.clone(),
            search: bounded(search, self.timeout),
        })?;
        // The repair's start is the old plan's placement k, in its role there.
        if let Some(node) = found.path.first_mut() {
            node.role = if k == 0 {
                NodeRole::Start
            } else {
                NodeRole::Intermediate
            };
        }
        let plan = &mut self.plan;
        plan.path.truncate(k);
        plan.path.append(&mut found.path);
        plan.transfers.truncate(k);
        plan.transfers.append(&mut found.transfers);
        plan.stats.searches += found.stats.searches;
        plan.stats.removed_edges += found.stats.removed_edges;
        plan.stats.moments_checked += found.stats.moments_checked;
        plan.stats.build_ms += found.stats.build_ms;
        plan.stats.search_ms += found.stats.search_ms;
        self.cursor.resume_at(k);
        self.repairs.push(Repair {
            transfer: k,
            failure,
        });
        Ok(())
    }

    /// The finished stream as a plan report: the sequence as spliced and every move
    /// handed out.
    pub fn finish(mut self) -> PlanReport {
        let motion = MotionPlan {
            moves: std::mem::take(&mut self.moves),
        };
        let plan = Ok(self.plan.clone());
        self.report(plan, Some(Ok(motion)))
    }

    fn report(
        mut self,
        plan: Result<RegraspPlan, PlanFailure>,
        motion: Option<Result<MotionPlan, MotionFailure>>,
    ) -> PlanReport {
        let stats = plan.as_ref().map(|p| p.stats).unwrap_or_default();
        let total_ms = self.began.elapsed().as_secs_f64() * 1e3;
        let timings = RequestTimings {
            precompute_ms: self.precompute_ms,
            graph_build_ms: stats.build_ms,
            search_ms: stats.search_ms,
            motion_ms: (total_ms - self.precompute_ms - stats.build_ms - stats.search_ms).max(0.0),
            total_ms,
        };
        PlanReport {
            part: self.part,
            plan,
            motion,
            timings,
            rejected: Rejections {
                moments: std::mem::take(&mut self.search.failed_moments),
                edges: std::mem::take(&mut self.search.removed),
                banned: self.bans,
                from_hand: Vec::new(),
            },
            from_hand: false,
        }
    }
}
