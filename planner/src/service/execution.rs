//! What an arm has under way: a job at its worker ([`Planning`]), and a plan on its way
//! to its executor ([`Execution`]): its segments, how many went out and which acks
//! are pending, the placements to check on the way, and what the executor last showed of
//! it. [`super::arm`] holds one per arm; [`super::stream`] advances it each loop turn;
//! [`super::rest`] and [`super::recovery`] make the cell's own.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use cell_ipc::services::Pending;
use cell_ipc::{JointState, PlacementRequest, Pose, SegmentAck, TrajectorySegment};

use super::events::Request;
use super::segments;
use super::watch::Progress;

pub struct Execution {
    /// The client's request; `None` for the cell's own plans (a held part put down, or a
    /// plan brought to rest on its path).
    pub request: Option<Request>,
    /// For a plan that brings another to rest on its path ([`super::rest::rest_on_path`]):
    /// the request whose plan it replaces.
    pub rest_of: Option<u64>,
    /// What the request asked (for a recovery, its plan id, arm and part).
    pub payload: PlacementRequest,
    pub part_goal: Pose,
    /// Where each intermediate placement should have left the part, checked when the
    /// segment that comes back for it starts, in plan order.
    pub rest_checks: VecDeque<RestCheck>,
    pub plan_id: u64,
    pub segments: Vec<Box<TrajectorySegment>>,
    /// More segments may follow (a streamed plan still planned): each sent segment says
    /// there is at least one more.
    pub open: bool,
    pub durations: Vec<f64>,
    pub sent: usize,
    pub pending: Vec<Pending<TrajectorySegment, SegmentAck>>,
    pub last_progress: Instant,
    /// The executor process the plan was sent to.
    pub executor_pid: u32,
    /// What the executor's state last showed of the plan, and since when.
    pub progress: Progress,
    pub progress_at: Instant,
    /// A segment the executor refused because it was stopped or faulted, and since when:
    /// its own abort (with the stop's or the fault's reason) ends the plan, or, if none
    /// comes within [`REFUSED_GRACE`], the refusal does.
    pub refused: Option<(Instant, String)>,
}

/// A job the arm's worker has under way.
pub struct Planning {
    pub job: u64,
    /// The client's request until its plan starts or fails; `None` for a recovery.
    pub request: Option<Request>,
    pub payload: PlacementRequest,
    pub began: Instant,
    /// A streamed plan's request, its moves' first segments, and when its first move
    /// went out.
    pub plan_request: Option<crate::plan::PlanRequest>,
    pub firsts: Vec<usize>,
    pub first_move_s: f64,
}

/// How long a plan whose segment a stopped or faulted executor refused waits for the
/// executor's own abort before it ends `executor_rejected`.
pub const REFUSED_GRACE: Duration = Duration::from_secs(2);

/// An intermediate placement the plan expects the part to rest on.
pub struct RestCheck {
    /// The segment that begins the approach to pick it up again.
    pub segment: usize,
    /// Which transfer picks it up (1 = after the first regrasp).
    pub transfer: usize,
    pub pose: Pose,
}

impl Execution {
    /// A plan of `segments` for `payload`, about to be sent to the executor whose latest
    /// state is `state`.
    pub fn new(
        request: Option<Request>,
        payload: PlacementRequest,
        segments: Vec<Box<TrajectorySegment>>,
        state: Option<JointState>,
    ) -> Self {
        let state = state.unwrap_or_default();
        Execution {
            request,
            payload,
            part_goal: Pose::default(),
            rest_checks: VecDeque::new(),
            plan_id: payload.request_id,
            durations: segments::durations(&segments),
            segments,
            open: false,
            sent: 0,
            pending: Vec::new(),
            last_progress: Instant::now(),
            executor_pid: state.executor_pid,
            progress: Progress::of(&state),
            progress_at: Instant::now(),
            refused: None,
            rest_of: None,
        }
    }

    /// Segments the executor has acknowledged: sent, no ack pending.
    pub fn streamed(&self) -> usize {
        self.sent.saturating_sub(self.pending.len())
    }
}

/// The request of a plan of the cell's own, `plan_id`, for arm `arm` and the part its
/// executor's `state` shows.
pub fn own_plan_payload(plan_id: u64, arm: &str, state: &JointState) -> PlacementRequest {
    PlacementRequest {
        request_id: plan_id,
        arm: cell_ipc::FixedText::truncated(arm),
        object: state.part_object,
        object_scale: state.part_scale,
        ..PlacementRequest::default()
    }
}

/// Each regrasp's placement, checked where the arm comes back for the part (the first
/// segment of its approach, `firsts` giving each move's first segment): a lean that slid
/// fails there, with its error, not at a grasp that closes on air.
pub fn rest_checks(
    moves: &[crate::motion::Move],
    firsts: &[usize],
    plan: &crate::graph::RegraspPlan,
) -> VecDeque<RestCheck> {
    moves
        .iter()
        .zip(firsts)
        .filter(|(m, _)| m.kind == crate::motion::MoveKind::Approach && m.transfer >= 1)
        .filter_map(|(m, &segment)| {
            let node = plan.path.get(m.transfer)?;
            Some(RestCheck {
                segment,
                transfer: m.transfer,
                pose: Pose::from_isometry(&node.world),
            })
        })
        .collect()
}
