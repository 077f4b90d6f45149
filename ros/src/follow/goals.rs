//! An action's bookkeeping: each goal's status as `GoalStatusArray` says it, its result
//! (`R`) once it has one, and the result requests that wait for it. The trajectory
//! controller's action and the cell's move action keep theirs so.

use std::time::{Duration, Instant};

use ros2_client::action::{GetResultResponse, GoalId, GoalInfo, GoalStatusEnum};
use ros2_client::action_msgs::{GoalStatus, GoalStatusArray};
use ros2_client::builtin_interfaces::Time;
use ros2_client::service::RmwRequestId;

/// How long an ended goal stays listed (and its result kept) for late readers.
pub const KEEP_ENDED: Duration = Duration::from_secs(30);

struct Entry<R> {
    info: GoalInfo,
    status: GoalStatusEnum,
    result: Option<R>,
    ended: Option<Instant>,
}

/// Every goal the server knows.
pub struct Goals<R> {
    entries: Vec<Entry<R>>,
    waiting: Vec<(RmwRequestId, GoalId)>,
    /// Set when a status changed and the array should go out again.
    pub changed: bool,
}

impl<R> Default for Goals<R> {
    fn default() -> Self {
        Self {
            entries: Vec::new(),
            waiting: Vec::new(),
            changed: false,
        }
    }
}

impl<R: Clone> Goals<R> {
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
    pub fn end(&mut self, goal_id: &GoalId, status: GoalStatusEnum, result: R) {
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
    /// nobody knows is answered at once, with status unknown and the result `unknown`
    /// makes.
    pub fn answers(
        &mut self,
        unknown: impl Fn() -> R,
    ) -> Vec<(RmwRequestId, GetResultResponse<R>)> {
        let mut out = Vec::new();
        let entries = &self.entries;
        self.waiting.retain(|(request, goal_id)| {
            let entry = entries.iter().find(|e| &e.info.goal_id == goal_id);
            let answer = match entry {
                None => Some(GetResultResponse {
                    status: GoalStatusEnum::Unknown,
                    result: unknown(),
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
