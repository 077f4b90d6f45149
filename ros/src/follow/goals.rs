//! An action's bookkeeping: each goal's status as `GoalStatusArray` says it, its result
//! (`R`) once it has one, and the result requests that wait for it. The trajectory
//! controller's action and the cell's move action keep theirs so.

use std::time::{Duration, Instant};

use ros2_client::action::{
    ActionServer, GetResultResponse, GoalId, GoalInfo, GoalStatusEnum, SendGoalResponse,
};
use ros2_client::action_msgs::{GoalStatus, GoalStatusArray};
use ros2_client::builtin_interfaces::Time;
use ros2_client::message::Message;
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
    changed: bool,
    /// When the array last went out.
    statuses_sent: Option<Instant>,
}

/// The status array goes out at least this often, changed or not.
const STATUSES_EVERY: Duration = Duration::from_secs(1);

impl<R> Default for Goals<R> {
    fn default() -> Self {
        Self {
            entries: Vec::new(),
            waiting: Vec::new(),
            changed: false,
            statuses_sent: None,
        }
    }
}

impl<R: Message + Clone + 'static> Goals<R> {
    /// Accepts goal `goal_id` of `request` on `server` and lists it: the face accepts every
    /// goal, then ends one it cannot run with its code and why (a rejection carries no text).
    pub fn accept<G: Message + Clone + 'static, F: Message>(
        &mut self,
        server: &ActionServer<G, R, F>,
        request: RmwRequestId,
        goal_id: GoalId,
    ) {
        let stamp = Time::now();
        let accepted = SendGoalResponse {
            accepted: true,
            stamp,
        };
        let _ = server.send_goal_response(request, accepted);
        self.add(goal_id, stamp);
    }

    /// Answers the result requests that can be answered (`unknown` for a goal nobody knows),
    /// and sends the status array when it changed or a second has passed.
    pub fn serve<G: Message + Clone + 'static, F: Message>(
        &mut self,
        server: &ActionServer<G, R, F>,
        unknown: impl Fn() -> R,
    ) {
        for (request, answer) in self.answers(unknown) {
            let _ = server.send_result(request, answer);
        }
        if self.changed
            || self
                .statuses_sent
                .is_none_or(|t| t.elapsed() > STATUSES_EVERY)
        {
            self.changed = false;
            self.statuses_sent = Some(Instant::now());
            let _ = server.send_goal_statuses(self.statuses());
        }
    }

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
