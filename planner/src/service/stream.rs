//! Streaming one plan to its executor, a loop turn at a time ([`advance`]): read the
//! segments' acks, see from the executor's state whether the plan completed, was aborted,
//! stalled or left a placed part off its pose, send the next segments within the look-ahead,
//! and say when a progress event is due. It decides nothing about the arm: it returns a
//! [`Step`] that [`super::arm`] carries out (answer the client, stop the arm, bring it to
//! rest on its path).

use std::time::{Duration, Instant};

use anyhow::Context;
use cell_ipc::services::RequestClient;
use cell_ipc::{
    AckStatus, ExecutorMode, FailureReason, JointState, RejectReason, SegmentAck, TrajectorySegment,
};

use super::events;
use super::execution::{Execution, REFUSED_GRACE};
use super::goal::{self, GoalTolerance};
use super::watch::Progress;

/// Segments sent ahead of the one executing.
pub const LOOKAHEAD_SEGMENTS: usize = 3;
/// Progress events at most this often.
const PROGRESS_PERIOD: Duration = Duration::from_millis(500);

/// What a loop turn found of the plan.
#[derive(Debug, PartialEq)]
pub enum Step {
    /// It goes on; with the share of its motion done when a progress event is due.
    Going(Option<f64>),
    /// The executor completed it: the goal check decides how it ends.
    Completed,
    /// Its first segment was refused for not starting where the arm will be, while
    /// another's motion (a ROS 2 trajectory) runs on the arm: the plan was made before that
    /// motion began and is stale; its request is planned again once the arm is idle.
    Stale(String),
    /// It ends with `reason` and `text`, after `then` is done to the arm.
    Ends {
        reason: FailureReason,
        text: String,
        then: Then,
    },
}

/// What must happen to the arm before a plan that ends is answered.
#[derive(Debug, PartialEq)]
pub enum Then {
    Nothing,
    /// Stop it: nothing of the plan may run later.
    Stop,
    /// Bring it to rest on the plan's path, saying `why`.
    RestOnPath(String),
}

/// What [`advance`] works with besides the plan: the arm's trajectory client, and the
/// cell's tolerances for a placed part and for an executor that makes no progress.
pub struct Streaming<'a> {
    pub trajectory: &'a RequestClient<TrajectorySegment, SegmentAck>,
    pub tolerance: GoalTolerance,
    pub stall_timeout: Duration,
}

/// One loop turn of `exe` against the executor's latest `state`. Errors only when a
/// segment could not be sent.
pub fn advance(
    exe: &mut Execution,
    state: &JointState,
    streaming: &Streaming,
) -> anyhow::Result<Step> {
    if let Some(ends) = read_acks(exe, state) {
        return Ok(ends);
    }
    if state.last_completed_plan_id == exe.plan_id {
        return Ok(Step::Completed);
    }
    let mode = ExecutorMode::try_from(state.mode).unwrap_or(ExecutorMode::Fault);
    let reason = FailureReason::try_from(state.last_abort).unwrap_or(FailureReason::Internal);
    if state.last_aborted_plan_id == exe.plan_id || mode == ExecutorMode::Fault {
        let text = events::executor_ended_text(reason, state);
        return Ok(Step::Ends {
            reason,
            text,
            then: Then::Nothing,
        });
    }
    if let Some((since, text)) = &exe.refused {
        if since.elapsed() > REFUSED_GRACE {
            let (reason, text) = (FailureReason::ExecutorRejected, text.clone());
            return Ok(Step::Ends {
                reason,
                text,
                then: Then::Nothing,
            });
        }
        // No more segments for a plan the executor refuses.
        return Ok(Step::Going(None));
    }
    if let Some(ends) = check_placed_part(exe, state, streaming.tolerance) {
        return Ok(ends);
    }
    let progress = Progress::of(state);
    // An arm the operator holds (a hold, or speed 0) waits on purpose: not a stall.
    if progress != exe.progress || state.operator_hold == 1 {
        exe.progress = progress;
        exe.progress_at = Instant::now();
    } else if exe.progress_at.elapsed() > streaming.stall_timeout {
        let text = format!(
            "the executor made no progress on the plan for {:.1} s ({}); stopped it",
            streaming.stall_timeout.as_secs_f64(),
            mode.name()
        );
        let reason = FailureReason::ExecutorStalled;
        return Ok(Step::Ends {
            reason,
            text,
            then: Then::Stop,
        });
    }
    let executing = match state.active_plan_id == exe.plan_id {
        true => state.active_segment as usize,
        false => 0,
    };
    send_ahead(exe, executing, streaming.trajectory)?;
    Ok(Step::Going(progress_due(exe, executing)))
}

/// Takes the acks that came: a rejection ends the plan (a link lost stops the arm too:
/// segments before it may have reached it); a refusal by a stopped or faulted executor
/// waits for the executor's own abort; a first segment that does not start where the arm
/// will be, with another's motion on the arm (`state`), is a stale plan.
fn read_acks(exe: &mut Execution, state: &JointState) -> Option<Step> {
    let mut rejected = None;
    let mut refused = None;
    let mut stale = None;
    let foreign = state.active_plan_id != 0 && state.active_plan_id != exe.plan_id;
    exe.pending.retain(|pending| match pending.receive() {
        Ok(Some(ack)) => {
            let ack = *ack.payload();
            let text = || {
                format!(
                    "segment {} rejected: {}",
                    ack.segment_index,
                    ack.text.to_display()
                )
            };
            match ack.validate() {
                Ok((AckStatus::Accepted, _)) => {}
                // The bridge answered: the segment never reached the executor.
                Ok((_, RejectReason::LinkLost)) => {
                    rejected = Some((FailureReason::LinkLost, text()));
                }
                // Stopped or faulted: the executor ends the plan with its reason.
                Ok((_, RejectReason::NotReady)) => refused = Some(text()),
                Ok((_, RejectReason::Discontinuous)) if ack.segment_index == 0 && foreign => {
                    stale = Some(text());
                }
                _ => rejected = Some((FailureReason::ExecutorRejected, text())),
            }
            false
        }
        _ => true,
    });
    if let Some(text) = refused {
        exe.refused.get_or_insert((Instant::now(), text));
    }
    if let Some(text) = stale {
        if exe.request.is_some() {
            return Some(Step::Stale(text));
        }
        rejected.get_or_insert((FailureReason::ExecutorRejected, text));
    }
    let (reason, text) = rejected?;
    let then = match reason {
        FailureReason::LinkLost => Then::Stop,
        _ => Then::Nothing,
    };
    Some(Step::Ends { reason, text, then })
}

/// Once the arm starts back for a placed part, is the part where the plan set it? If
/// not, the plan ends `part_off_goal` with the arm brought to rest on its path.
fn check_placed_part(
    exe: &mut Execution,
    state: &JointState,
    tolerance: GoalTolerance,
) -> Option<Step> {
    let check = exe.rest_checks.front()?;
    if state.active_plan_id != exe.plan_id || (state.active_segment as usize) < check.segment {
        return None;
    }
    let off = goal::placed_part_off(check, &state.part_pose, tolerance);
    exe.rest_checks.pop_front();
    let text = off?;
    let why = format!(
        "request {}: a placed part is off its pose",
        exe.payload.request_id
    );
    let reason = FailureReason::PartOffGoal;
    Some(Step::Ends {
        reason,
        text,
        then: Then::RestOnPath(why),
    })
}

/// Sends the next segments: up to [`LOOKAHEAD_SEGMENTS`] past the one `executing`, two
/// acks pending at most.
fn send_ahead(
    exe: &mut Execution,
    executing: usize,
    trajectory: &RequestClient<TrajectorySegment, SegmentAck>,
) -> anyhow::Result<()> {
    while exe.sent < exe.segments.len()
        && exe.sent < executing + LOOKAHEAD_SEGMENTS
        && exe.pending.len() < 2
    {
        let count = match exe.open {
            true => exe.sent + 2,
            false => exe.segments.len(),
        };
        exe.segments[exe.sent].segment_count = count as u32;
        let pending = trajectory
            .send(&exe.segments[exe.sent])
            .context("sending a segment")?;
        exe.pending.push(pending);
        exe.sent += 1;
    }
    Ok(())
}

/// The share of the plan's motion done, when a progress event is due (every
/// [`PROGRESS_PERIOD`]).
fn progress_due(exe: &mut Execution, executing: usize) -> Option<f64> {
    if exe.last_progress.elapsed() < PROGRESS_PERIOD {
        return None;
    }
    exe.last_progress = Instant::now();
    let total: f64 = exe.durations.iter().sum();
    let done: f64 = exe.durations[..executing.min(exe.durations.len())]
        .iter()
        .sum();
    Some(match total > 0.0 {
        true => (done / total).clamp(0.0, 1.0),
        false => 0.0,
    })
}
