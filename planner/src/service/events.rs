//! What the planner tells a request's client and the operator: the `PlanEvent`s of a
//! request (accepted, planned, failed, aborted; their wire reasons and texts) and the
//! notes of the cell's own plans (recoveries, repairs, rests on the path), to stderr and
//! the recording. A leaf of the service: [`super::arm`], [`super::stream`],
//! [`super::goal`] and [`super::worker`] word their news here.

use cell_ipc::services::{Active, RequestServer};
use cell_ipc::{FailureReason, FixedText, JointState, PlacementRequest, PlanEvent, PlanEventKind};

use crate::plan::{PlanFailure, PlanReport};
use crate::viz::{Level, PlanLog};

/// The planner's `cell/plan` server, and one request it has taken.
pub type PlanServer = RequestServer<PlacementRequest, PlanEvent>;
pub type Request = Active<PlacementRequest, PlanEvent>;

pub fn event(request: &PlacementRequest, kind: PlanEventKind) -> PlanEvent {
    PlanEvent::new(request.request_id, kind)
}

pub fn failed(
    request: &PlacementRequest,
    kind: PlanEventKind,
    reason: FailureReason,
    text: &str,
) -> PlanEvent {
    PlanEvent {
        reason: reason.code(),
        text: FixedText::truncated(text),
        ..event(request, kind)
    }
}

/// Ends `request` with a failed or aborted event, and logs why: "refused" for a request
/// no arm took (`arm` is `None`), "failed" or "aborted" for an arm's.
pub fn end_with_failure(
    plans: &PlanServer,
    log: &mut PlanLog,
    arm: Option<&str>,
    request: &Request,
    (kind, reason): (PlanEventKind, FailureReason),
    text: &str,
) {
    let r = *request.payload();
    let verb = match (kind, arm) {
        (PlanEventKind::Aborted, _) => "aborted",
        (_, None) => "refused",
        _ => "failed",
    };
    log.event(
        arm,
        &format!("request {} {verb}: {text}", r.request_id),
        Level::Error,
    );
    let _ = plans.respond(request, &failed(&r, kind, reason, text));
}

/// The line logged when `r` is accepted: its part, start and goal.
pub fn accepted_text(r: &PlacementRequest) -> String {
    format!(
        "request {} accepted: {} from ({:.3}, {:.3}, {:.0}°, P{}) to ({:.3}, {:.3}, {:.0}°, P{})",
        r.request_id,
        r.object.to_display(),
        r.start.x_m,
        r.start.y_m,
        r.start.yaw_rad.to_degrees(),
        r.start.placement_id,
        r.goal.x_m,
        r.goal.y_m,
        r.goal.yaw_rad.to_degrees(),
        r.goal.placement_id
    )
}

/// The wire's reason for a request whose plan `plan` is, or (`Ok`) whose motion failed.
pub fn plan_failure_reason(plan: &Result<crate::graph::RegraspPlan, PlanFailure>) -> FailureReason {
    // The wire has no motion-failure code: blocked motion reads as a graph with no
    // feasible path left, which is what it amounts to after the retries.
    match plan {
        Err(PlanFailure::StartUnreachable | PlanFailure::NoPlaceFromHand { .. }) => {
            FailureReason::StartUnreachable
        }
        Err(PlanFailure::GoalUnreachable) => FailureReason::GoalUnreachable,
        Err(PlanFailure::NoCommonGrasp) => FailureReason::NoCommonGrasp,
        Err(PlanFailure::InvalidRequest(_)) => FailureReason::InvalidRequest,
        Err(PlanFailure::Timeout { .. }) => FailureReason::PlanTimeout,
        Err(PlanFailure::GraphDisconnected { .. }) | Ok(_) => FailureReason::GraphDisconnected,
    }
}

/// The `planned` event of `report` (a plan with its motion) in `segments` segments, with
/// the runners-up's costs and `note` after the summary.
pub fn planned_event(
    r: &PlacementRequest,
    report: &PlanReport,
    runners_up: &[f64],
    segments: usize,
    note: &str,
) -> PlanEvent {
    let (Ok(plan), Some(Ok(motion))) = (&report.plan, &report.motion) else {
        return event(r, PlanEventKind::Planned);
    };
    let goal = plan.path.last().map(|n| n.world).unwrap_or_default();
    let mut runner_up_s = [0.0; cell_ipc::RUNNERS_UP];
    for (slot, cost) in runner_up_s.iter_mut().zip(runners_up) {
        *slot = *cost;
    }
    // From the hand, every placement before the goal is one more than the grip needed.
    let regrasps = match report.from_hand {
        true => plan.path.len() - 1,
        false => plan.regrasps(),
    };
    PlanEvent {
        regrasps: regrasps as u32,
        segments: segments as u32,
        duration_s: motion.duration_s(),
        alternatives: 1 + runners_up.len() as u32,
        runner_up_s,
        from_hand: u32::from(report.from_hand),
        part_goal: cell_ipc::Pose::from_isometry(&goal),
        text: FixedText::truncated(&format!(
            "{}{} transfers, {:.2} s of motion{}{note}",
            if report.from_hand {
                "from the hand: a place, then "
            } else {
                ""
            },
            plan.transfers.len(),
            motion.duration_s(),
            cell_ipc::comparison_text(1 + runners_up.len(), runners_up)
        )),
        ..event(r, PlanEventKind::Planned)
    }
}

/// A recovery's or repair's news, for the operator (the planner's stderr, which `cell run`
/// shows) and the recording.
pub fn recovery_note(arm: &str, log: &mut PlanLog, text: &str, level: Level) {
    eprintln!("planner: {arm}: {text}");
    log.event(Some(arm), text, level);
}

/// Why the executor ended a plan, as the client reads it: the reason, the gripper's fault
/// or the joint it names, the executor's mode and where the part is.
pub fn executor_ended_text(reason: FailureReason, state: &JointState) -> String {
    let mode =
        cell_ipc::ExecutorMode::try_from(state.mode).unwrap_or(cell_ipc::ExecutorMode::Fault);
    let at = state.part_pose.translation_m;
    let gripper = match reason {
        FailureReason::GripperFault => cell_gripper::robotiq::state_fault_text(state.gripper_fault)
            .map_or_else(String::new, |t| format!(" ({t})")),
        _ => String::new(),
    };
    let gripper = gripper + &joint_detail(reason, state);
    format!(
        "the executor ended the plan: {}{gripper} ({}); the part is at [{:.4}, {:.4}, {:.4}] m",
        reason.name(),
        mode.name(),
        at[0],
        at[1],
        at[2]
    )
}

/// What an abort that names a joint says of it: " (J2 0.0123 rad from its goal, moving at
/// 0.0004 rad/s)", or nothing.
fn joint_detail(reason: FailureReason, state: &JointState) -> String {
    let j = state.abort_joint as usize;
    if !(1..=6).contains(&j) {
        return String::new();
    }
    match reason {
        FailureReason::GoalToleranceViolated => format!(
            " (J{j} {:.4} rad from its goal, moving at {:.4} rad/s, after the goal time)",
            state.abort_error,
            state.velocities_rad_s[j - 1].abs()
        ),
        FailureReason::PathTolerance => {
            format!(" (J{j} {:.4} rad off its path)", state.abort_error)
        }
        _ => String::new(),
    }
}

/// The note of a cell's own plan that completed: a held part put down, or request
/// `rest_of`'s arm brought to rest on its path.
pub fn own_plan_done_text(rest_of: Option<u64>, state: &JointState) -> String {
    let [x, y, z] = state.part_pose.translation_m;
    let part = cell_ipc::PartStatus::try_from(state.part_status).map_or("unknown", |s| s.name());
    match rest_of {
        Some(id) => format!(
            "request {id}'s arm came to rest on its path; the part is at [{x:.3}, {y:.3}, {z:.3}] m ({part})"
        ),
        None => format!("recovery done: the part rests at [{x:.3}, {y:.3}, {z:.3}] m ({part})"),
    }
}

/// Why the requests waiting for arm `arm` fail: it is faulted (`reason`) and was not reset
/// within `waited`.
pub fn faulted_text(arm: &str, reason: FailureReason, waited: std::time::Duration) -> String {
    format!(
        "arm `{arm}` is faulted ({}) and was not reset within {:.0} s; reset it before sending tasks",
        reason.name(),
        waited.as_secs_f64()
    )
}
