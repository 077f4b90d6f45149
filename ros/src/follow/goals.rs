//! The action's bookkeeping: each goal's status as `GoalStatusArray` says it, its result
//! once it has one, and the result requests that wait for it.

use std::time::{Duration, Instant};

use ros2_client::action::{GetResultResponse, GoalId, GoalInfo, GoalStatusEnum};
use ros2_client::action_msgs::{GoalStatus, GoalStatusArray};
use ros2_client::builtin_interfaces::Time;
use ros2_client::service::RmwRequestId;

use super::msg::FollowResult;

/// How long an ended goal stays listed (and its result kept) for late readers.
pub const KEEP_ENDED: Duration = Duration::from_secs(30);

struct Entry {
    info: GoalInfo,
    status: GoalStatusEnum,
    result: Option<FollowResult>,
    ended: Option<Instant>,
}

/// Every goal the server knows.
#[derive(Default)]
pub struct Goals {
    entries: Vec<Entry>,
    waiting: Vec<(RmwRequestId, GoalId)>,
    /// Set when a status changed and the array should go out again.
    pub changed: bool,
}

impl Goals {
    pub fn add(&mut self, goal_id: GoalId, stamp: Time) {
        self.entries.push(Entry {
            info: GoalInfo { goal_id, stamp },
            status: GoalStatusEnum::Accepted,
            result: None,
            ended: None,
        });
        self.changed = true;
    }

    pub fn set(&mut self, goal_id: &GoalId, status: GoalStatusEnum) {
        if let Some(e) = self.entries.iter_mut().find(|e| &e.info.goal_id == goal_id)
            && e.result.is_none()
        {
            e.status = status;
            self.changed = true;
        }
    }

    /// Ends the goal with `status` and `result` (once: a goal that has ended stays so).
    pub fn end(&mut self, goal_id: &GoalId, status: GoalStatusEnum, result: FollowResult) {
        if let Some(e) = self.entries.iter_mut().find(|e| &e.info.goal_id == goal_id)
            && e.result.is_none()
        {
            e.status = status;
            e.result = Some(result);
            e.ended = Some(Instant::now());
            self.changed = true;
        }
    }

    /// A client asks for the result of `goal_id`: answered when there is one.
    pub fn wait_for_result(&mut self, request: RmwRequestId, goal_id: GoalId) {
        self.waiting.push((request, goal_id));
    }

    /// The result requests that can be answered now, and with what; a request for a goal
    /// nobody knows is answered at once, with status unknown.
    pub fn answers(&mut self) -> Vec<(RmwRequestId, GetResultResponse<FollowResult>)> {
        let mut out = Vec::new();
        let entries = &self.entries;
        self.waiting.retain(|(request, goal_id)| {
            let entry = entries.iter().find(|e| &e.info.goal_id == goal_id);
            let answer = match entry {
                None => Some(GetResultResponse {
                    status: GoalStatusEnum::Unknown,
                    result: FollowResult {
                        error_code: super::msg::INVALID_GOAL,
                        error_string: "no such goal".into(),
                    },
                }),
                Some(e) => e.result.clone().map(|result| GetResultResponse {
                    status: e.status,
                    result,
                }),
            };
            match answer {
                Some(a) => {
                    out.push((*request, a));
                    false
                }
                None => true,
            }
        });
        out
    }

    /// The status array, after dropping goals that ended long ago.
    pub fn statuses(&mut self) -> GoalStatusArray {
        self.entries
            .retain(|e| e.ended.is_none_or(|t| t.elapsed() < KEEP_ENDED));
        GoalStatusArray {
            status_list: self
                .entries
                .iter()
                .map(|e| GoalStatus {
                    goal_info: e.info.clone(),
                    status: e.status,
                })
                .collect(),
        }
    }
}
