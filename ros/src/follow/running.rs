//! A ROS 2 motion on its way through the executor: its segments streamed as the executor
//! takes them, its outcome read from the executor's state, its rest on its path when it is
//! cancelled or gives way to a newer one.

use std::time::{Duration, Instant};

use cell_ipc::services::{MAX_SEGMENTS_IN_FLIGHT, Pending, RequestClient};
use cell_ipc::{
    AckStatus, FailureReason, JOINTS, JointState, SEGMENT_CAPACITY, SegmentAck, TrajectorySegment,
};
use cell_planner::motion::timing::TimingLimits;
use cell_planner::service::rest_on_path;
use ros2_client::action::{
    CancelGoalRequest, CancelGoalResponse, GoalId, GoalInfo, GoalStatusEnum,
};
use ros2_client::action_msgs::CancelGoalResponseEnum;
use ros2_client::builtin_interfaces::Time;

use super::msg::{
    Duration as RosDuration, Feedback, FollowResult, GOAL_TOLERANCE_VIOLATED, INVALID_GOAL,
    JointTrajectoryPoint, PATH_TOLERANCE_VIOLATED, SUCCESSFUL,
};
use crate::msg::Header;

/// Feedback while a goal runs: 20 Hz.
const FEEDBACK_PERIOD: Duration = Duration::from_millis(50);

/// The outcome a motion ends with.
pub type Outcome = (GoalStatusEnum, FollowResult);

pub struct Running {
    /// The action goal it serves (`None`: a topic trajectory, or a goal already ended).
    pub goal_id: Option<GoalId>,
    /// The action client that sent it (the writer of its request).
    pub client: Option<ros2_client::Gid>,
    plan_id: u64,
    segments: Vec<Box<TrajectorySegment>>,
    sent: usize,
    pending: Vec<Pending<TrajectorySegment, SegmentAck>>,
    /// The knot of each of the goal's points.
    point_knots: Vec<usize>,
    last_feedback: Instant,
    /// The plan that brings it to rest on its path, once sent, and what it then ends with.
    rest: Option<(u64, Outcome)>,
}

fn result(error_code: i32, error_string: impl Into<String>) -> FollowResult {
    FollowResult {
        error_code,
        error_string: error_string.into(),
    }
}

impl Running {
    pub fn new(
        goal_id: Option<GoalId>,
        segments: Vec<Box<TrajectorySegment>>,
        point_knots: Vec<usize>,
    ) -> Self {
        Self {
            goal_id,
            client: None,
            plan_id: segments[0].plan_id,
            segments,
            sent: 0,
            pending: Vec::new(),
            point_knots,
            last_feedback: Instant::now(),
            rest: None,
        }
    }

    /// Streams what the executor has room for and reads its answers; the outcome once
    /// the motion has ended.
    pub fn step(
        &mut self,
        state: &JointState,
        trajectory: &RequestClient<TrajectorySegment, SegmentAck>,
    ) -> Option<Outcome> {
        if let Some(refused) = self.read_acks() {
            return Some(refused);
        }
        while self.sent < self.segments.len() && self.pending.len() < MAX_SEGMENTS_IN_FLIGHT {
            match trajectory.send(&self.segments[self.sent]) {
                Ok(p) => self.pending.push(p),
                Err(e) => {
                    return Some((
                        GoalStatusEnum::Aborted,
                        result(INVALID_GOAL, format!("the executor cannot be reached: {e}")),
                    ));
                }
            }
            self.sent += 1;
        }
        if let Some((rest_id, outcome)) = &self.rest {
            let over = [self.plan_id, *rest_id]
                .iter()
                .any(|id| state.last_completed_plan_id == *id || state.last_aborted_plan_id == *id);
            let moving = state.active_plan_id == self.plan_id || state.active_plan_id == *rest_id;
            return (over && !moving).then(|| outcome.clone());
        }
        if state.last_completed_plan_id == self.plan_id {
            return Some((GoalStatusEnum::Succeeded, result(SUCCESSFUL, "")));
        }
        (state.last_aborted_plan_id == self.plan_id).then(|| aborted(state))
    }

    /// The executor's answers; a refusal ends the motion (before its rest, if one was
    /// sent: then the refusal was of the rest, and the motion runs to its end).
    fn read_acks(&mut self) -> Option<Outcome> {
        let mut refused = None;
        let rest = self.rest.is_some();
        self.pending.retain(|p| match p.receive() {
            Ok(Some(ack)) => {
                let ack = *ack.payload();
                if !matches!(ack.validate(), Ok((AckStatus::Accepted, _))) && ack.plan_id != 0 {
                    refused = Some((
                        ack.plan_id,
                        ack.segment_index,
                        ack.text.to_display().to_string(),
                    ));
                }
                false
            }
            _ => true,
        });
        let (plan, index, text) = refused?;
        if rest && plan != self.plan_id {
            eprintln!("ros: the rest on its path was refused ({text}); the motion runs to its end");
            if let Some((_, outcome)) = &mut self.rest {
                outcome.1.error_string = format!(
                    "{}; the arm could not stop on its path ({text}) and ran to the trajectory's end",
                    outcome.1.error_string
                );
            }
            return None;
        }
        Some((
            GoalStatusEnum::Aborted,
            result(
                INVALID_GOAL,
                format!("the executor refused segment {index}: {text}"),
            ),
        ))
    }

    /// Brings the motion to rest on its path, to end with `outcome`; where it cannot be
    /// (not yet running, or already slowing), it runs to its end and then ends so.
    pub fn rest(
        &mut self,
        state: Option<&JointState>,
        trajectory: &RequestClient<TrajectorySegment, SegmentAck>,
        limits: &TimingLimits,
        next_plan: &mut u64,
        outcome: Outcome,
    ) {
        if self.rest.is_some() {
            return;
        }
        *next_plan += 1;
        let streamed = self.sent.saturating_sub(self.pending.len());
        let planned = state
            .ok_or_else(|| "no state".to_string())
            .and_then(|s| rest_on_path(&self.segments, streamed, s, limits, *next_plan));
        let mut outcome = outcome;
        match planned {
            Ok(rest) => {
                // Nothing after the switch is sent any more.
                self.segments.truncate(self.sent);
                match trajectory.send(&rest.segment) {
                    Ok(p) => self.pending.push(p),
                    Err(e) => {
                        outcome.1.error_string += &format!("; the rest could not be sent: {e}")
                    }
                }
            }
            Err(why) => {
                outcome.1.error_string +=
                    &format!("; it could not come to rest on its path ({why}) and runs to its end");
            }
        }
        self.rest = Some((*next_plan, outcome));
    }

    pub fn feedback_due(&mut self) -> bool {
        let due = self.last_feedback.elapsed() >= FEEDBACK_PERIOD;
        if due {
            self.last_feedback = Instant::now();
        }
        due
    }

    /// Where the arm should be, where it is, the difference, and which of the goal's points
    /// it is heading for.
    pub fn feedback(&self, state: &JointState, names: &[String]) -> Feedback {
        let point = |q: &[f64; JOINTS], v: &[f64; JOINTS]| JointTrajectoryPoint {
            positions: q.to_vec(),
            velocities: v.to_vec(),
            time_from_start: RosDuration::default(),
            ..Default::default()
        };
        let desired = point(
            &state.commanded_positions_rad,
            &state.commanded_velocities_rad_s,
        );
        let actual = point(&state.positions_rad, &state.velocities_rad_s);
        let diff = |a: &[f64; JOINTS], b: &[f64; JOINTS]| -> [f64; JOINTS] {
            std::array::from_fn(|j| a[j] - b[j])
        };
        let error = point(
            &diff(&state.commanded_positions_rad, &state.positions_rad),
            &diff(&state.commanded_velocities_rad_s, &state.velocities_rad_s),
        );
        let knot = if state.active_plan_id == self.plan_id {
            state.active_segment as usize * (SEGMENT_CAPACITY - 1) + state.active_waypoint as usize
        } else {
            0
        };
        Feedback {
            header: Header {
                stamp: Time::now(),
                frame_id: String::new(),
            },
            joint_names: names.to_vec(),
            desired,
            actual,
            error,
            // The goal's point the arm heads for: the first whose knot is still ahead.
            index: self
                .point_knots
                .iter()
                .position(|k| *k > knot)
                .unwrap_or(self.point_knots.len().saturating_sub(1)) as i32,
            multi_dof_joint_names: Vec::new(),
            multi_dof_desired: Default::default(),
            multi_dof_actual: Default::default(),
            multi_dof_error: Default::default(),
            multi_dof_index: 0,
        }
    }
}

/// The executor's abort of the motion as the action's outcome.
fn aborted(state: &JointState) -> Outcome {
    let reason = FailureReason::try_from(state.last_abort).unwrap_or(FailureReason::Internal);
    let code = match reason {
        FailureReason::PathTolerance => PATH_TOLERANCE_VIOLATED,
        FailureReason::GoalToleranceViolated => GOAL_TOLERANCE_VIOLATED,
        _ => INVALID_GOAL,
    };
    let joint = match state.abort_joint {
        0 => String::new(),
        j => format!(" (joint_{j}, off by {:.4})", state.abort_error),
    };
    (
        GoalStatusEnum::Aborted,
        result(
            code,
            format!("the executor aborted the motion: {}{joint}", reason.name()),
        ),
    )
}

/// Which goals a cancel request names (all: the zero id).
pub fn cancelled_goal(request: &CancelGoalRequest) -> Option<GoalInfo> {
    // ros2-client keeps the request's fields to itself; its serde form has them.
    let value = serde_json::to_value(request).ok()?;
    serde_json::from_value(value.get("goal_info")?.clone()).ok()
}

/// The answer to a cancel request that cancels `goals`.
pub fn cancel_response(goals: &[GoalId]) -> CancelGoalResponse {
    CancelGoalResponse {
        return_code: if goals.is_empty() {
            CancelGoalResponseEnum::UnknownGoal
        } else {
            CancelGoalResponseEnum::None
        },
        goals_canceling: goals
            .iter()
            .map(|id| GoalInfo {
                goal_id: *id,
                stamp: Time::now(),
            })
            .collect(),
    }
}
