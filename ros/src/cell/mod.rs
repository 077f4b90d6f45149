//! The cell's own face ([`msg`], `ros/interfaces/cell_msgs`): the action `/cell/move_part`
//! hands a task to the running cell's queue (`<root>/tasks`, the queue of the task file and
//! of `cell submit`) and follows it to its end; [`world`] publishes the world state and
//! serves the operator's commands.
//!
//! A goal is accepted, then handed in: the cell refuses one it cannot take (an unknown
//! arm, a scale out of range: ABORTED with why) or queues it. Feedback says its phase
//! (queued, planned, executing, retrying), percent and regrasps; the result says whether
//! its part came to rest at its goal within the cell's tolerances, how far off, and the
//! planner's reason when it did not. A cancel lets the task go: the cell drops it from its
//! queue or stops its arm on its path, and the goal ends CANCELED.

pub mod msg;
pub mod world;

use anyhow::Context as _;
use cell_ipc::services::{Pending, RequestClient, task_client};
use cell_ipc::{
    FixedText, Ipc, PlanEventKind, ServiceNames, SupportMode, TaskStage, TaskSubmission, TaskUpdate,
};
use iceoryx2::node::Node as IpcNode;
use ros2_client::action::{ActionServer, GoalId, GoalStatusEnum};
use ros2_client::{ActionTypeName, Name, Node, ServiceMapping};

use crate::follow::goals::Goals;
use crate::follow::{Control, action_qos, take};
use msg::{MoveFeedback, MoveGoal, MoveResult};

/// The namespace of the cell's own interfaces.
pub const NAMESPACE: &str = "/cell";

/// A goal handed to the cell, until it ends.
struct Open {
    goal_id: GoalId,
    name: String,
    pending: Pending<TaskSubmission, TaskUpdate>,
    queued: bool,
    regrasps: u32,
}

/// The move action's server.
pub struct MoveParts {
    control: Control,
    server: ActionServer<MoveGoal, MoveResult, MoveFeedback>,
    tasks: RequestClient<TaskSubmission, TaskUpdate>,
    goals: Goals<MoveResult>,
    open: Vec<Open>,
    named: u64,
    /// Goals, cancels and result requests that did not decode.
    pub malformed: u64,
    /// Goals that ended: succeeded, and not.
    pub succeeded: u64,
    pub failed: u64,
}

impl MoveParts {
    pub fn new(
        node: &mut Node,
        ipc: &IpcNode<Ipc>,
        names: &ServiceNames,
        control: Control,
    ) -> anyhow::Result<Self> {
        let action = Name::new(NAMESPACE, "move_part")
            .map_err(|e| anyhow::anyhow!("ROS 2 name {NAMESPACE}/move_part: {e:?}"))?;
        let server = node
            .create_action_server(
                ServiceMapping::Enhanced,
                &action,
                &ActionTypeName::new("cell_msgs", "MovePart"),
                action_qos(),
            )
            .context("creating the action /cell/move_part")?;
        Ok(Self {
            control,
            server,
            tasks: task_client(ipc, names)?,
            goals: Goals::default(),
            open: Vec::new(),
            named: 0,
            malformed: 0,
            succeeded: 0,
            failed: 0,
        })
    }

    /// One turn: new goals, cancels and result requests; the open tasks' news.
    pub fn step(&mut self) {
        self.take_goals();
        self.take_cancels();
        let results = take(|| self.server.receive_result_request(), &mut self.malformed);
        for (request, r) in results {
            self.goals.wait_for_result(request, r.goal_id);
        }
        let mut ended = Vec::new();
        for (i, open) in self.open.iter_mut().enumerate() {
            match news(open, &self.server) {
                Some(result) => ended.push((i, result)),
                None => continue,
            }
        }
        for (i, result) in ended.into_iter().rev() {
            let open = self.open.remove(i);
            self.end(&open.goal_id, &open.name, result);
        }
        let unknown = || MoveResult::ended("unknown", "", "no such goal");
        self.goals.serve(&self.server, unknown);
    }

    fn end(&mut self, goal_id: &GoalId, name: &str, result: MoveResult) {
        let status = if result.success {
            self.succeeded += 1;
            GoalStatusEnum::Succeeded
        } else if result.outcome.starts_with("cancelled") {
            GoalStatusEnum::Canceled
        } else {
            self.failed += 1;
            GoalStatusEnum::Aborted
        };
        eprintln!(
            "ros: move `{name}` ended {status:?}: {}{}",
            result.outcome,
            if result.text.is_empty() {
                String::new()
            } else {
                format!(" ({})", result.text)
            }
        );
        self.goals.end(goal_id, status, result);
    }

    /// New goals are accepted, then handed to the cell (or end with why they cannot be).
    fn take_goals(&mut self) {
        let goals = take(|| self.server.receive_goal(), &mut self.malformed);
        for (request, new) in goals {
            self.goals.accept(&self.server, request, new.goal_id);
            self.named += 1;
            let name = match new.goal.name.trim() {
                "" => format!("ros move {}", self.named),
                name => name.to_string(),
            };
            let handed = match self.control {
                Control::Off => Err(
                    "this cell's [ros] control is \"off\": ROS 2 may watch the cell but not hand it tasks (set control = \"when_idle\" in the cell file)".to_string(),
                ),
                Control::WhenIdle => submission(&name, &new.goal).and_then(|s| {
                    self.tasks
                        .send(&s)
                        .map_err(|e| format!("the cell's task queue: {e}"))
                }),
            };
            match handed {
                Ok(pending) => {
                    eprintln!("ros: move `{name}` handed to the cell");
                    self.goals.set(&new.goal_id, GoalStatusEnum::Executing);
                    self.open.push(Open {
                        goal_id: new.goal_id,
                        name,
                        pending,
                        queued: false,
                        regrasps: 0,
                    });
                }
                Err(why) => {
                    let result = MoveResult::ended("refused", "", &why);
                    self.end(&new.goal_id, &name, result);
                }
            }
        }
    }

    /// A cancelled goal's task is let go: the cell drops it or stops its arm on its path.
    fn take_cancels(&mut self) {
        let cancels = take(|| self.server.receive_cancel_request(), &mut self.malformed);
        for (request, cancel) in cancels {
            let Some(info) = crate::follow::cancelled_goal(&cancel) else {
                continue;
            };
            let all = info.goal_id == GoalId::ZERO;
            let mut canceling = Vec::new();
            for open in self
                .open
                .extract_if(.., |o| all || o.goal_id == info.goal_id)
            {
                canceling.push(open.goal_id);
                let result = MoveResult {
                    regrasps: open.regrasps,
                    ..MoveResult::ended(
                        "cancelled",
                        "",
                        "cancelled over ROS 2: the cell dropped the task or stopped its arm on its path",
                    )
                };
                self.goals.set(&open.goal_id, GoalStatusEnum::Canceling);
                self.goals
                    .end(&open.goal_id, GoalStatusEnum::Canceled, result);
                eprintln!("ros: move `{}` cancelled", open.name);
            }
            let _ = self
                .server
                .send_cancel_response(request, crate::follow::cancel_response(&canceling));
        }
    }
}

/// The submission of goal `goal` named `name`, or why it cannot be one.
pub fn submission(name: &str, goal: &MoveGoal) -> Result<TaskSubmission, String> {
    fn fixed<const N: usize>(what: &str, value: &str) -> Result<FixedText<N>, String> {
        FixedText::new(value).map_err(|e| {
            format!(
                "the {what} is {} bytes; it holds at most {}",
                e.len, e.capacity
            )
        })
    }
    let support = match goal.support.as_str() {
        "planar" => SupportMode::Planar,
        "pin" => SupportMode::Pin,
        "mixed" | "" => SupportMode::Mixed,
        other => {
            return Err(format!(
                "support \"{other}\" is none of \"planar\", \"pin\", \"mixed\""
            ));
        }
    };
    let pose = |p: &msg::TablePose| [p.x, p.y, p.yaw, f64::from(p.placement)];
    let submission = TaskSubmission {
        name: fixed("name", name)?,
        arm: fixed("arm name", &goal.arm)?,
        object: fixed("object", &goal.object)?,
        scale: if goal.scale == 0.0 { 1.0 } else { goal.scale },
        from: pose(&goal.from_pose),
        to: pose(&goal.to_pose),
        has_from: u32::from(goal.has_from),
        support: support.code(),
    };
    submission.validate().map_err(|e| e.to_string())?;
    Ok(submission)
}

/// Reads `open`'s updates: feedback goes out; the result when its task has ended.
fn news(
    open: &mut Open,
    server: &ActionServer<MoveGoal, MoveResult, MoveFeedback>,
) -> Option<MoveResult> {
    loop {
        let update = match open.pending.receive() {
            Ok(Some(response)) => *response.payload(),
            Ok(None) => break,
            Err(e) => return Some(MoveResult::ended("aborted", "", &e.to_string())),
        };
        let Ok(stage) = update.validate() else {
            continue;
        };
        let event = update.event;
        let text = update.text.to_display().to_string();
        if event.regrasps > 0 {
            open.regrasps = event.regrasps;
        }
        let phase = match stage {
            TaskStage::Queued => {
                open.queued = true;
                "queued"
            }
            TaskStage::Refused => return Some(MoveResult::ended("refused", "", &text)),
            TaskStage::Settled => return Some(settled(&update, open.regrasps)),
            TaskStage::Retrying => "retrying",
            TaskStage::Event => match PlanEventKind::try_from(event.kind) {
                Ok(PlanEventKind::Planned) => "planned",
                Ok(PlanEventKind::Executing) => "executing",
                _ => continue,
            },
        };
        let feedback = MoveFeedback {
            phase: phase.into(),
            percent: (event.progress * 100.0).clamp(0.0, 100.0),
            regrasps: open.regrasps,
        };
        let _ = server.send_feedback(open.goal_id, feedback);
    }
    if !open.pending.is_connected() {
        let why = if open.queued {
            "the cell ended before the task did"
        } else {
            "no cell takes tasks here (start it with `cell run --serve`)"
        };
        return Some(MoveResult::ended("aborted", "", why));
    }
    None
}

/// The result of a task that settled as `update` says.
fn settled(update: &TaskUpdate, regrasps: u32) -> MoveResult {
    let event = update.event;
    let outcome = update.text.to_display().to_string();
    let done = event.kind == PlanEventKind::Done.code();
    let (m, deg) = if done {
        event.pose_error()
    } else {
        (f64::NAN, f64::NAN)
    };
    let reason = cell_ipc::FailureReason::try_from(event.reason)
        .ok()
        .filter(|r| *r != cell_ipc::FailureReason::None)
        .map_or(String::new(), |r| snake_case(r.name()));
    MoveResult {
        success: update.success == 1,
        outcome,
        reason,
        text: event.text.to_display().to_string(),
        position_error: m,
        angle_error: deg,
        regrasps,
        retries: update.retries,
    }
}

/// `UnknownObject` as `unknown_object`: a code's name as the cell's lines say it.
pub fn snake_case(name: &str) -> String {
    let mut out = String::new();
    for (i, c) in name.chars().enumerate() {
        if c.is_ascii_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.push(c.to_ascii_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}
