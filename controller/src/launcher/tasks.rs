//! What `cell run` is asked and answers: its options, each task's request and result, the
//! report, and where the supervision loop's tasks come from ([`TaskFeed`]). A leaf of the
//! launcher: [`super::run`], [`super::supervise`] and [`super::soak`] share it.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context;
use cell_config::TaskConfig;
use cell_ipc::services::Pending;
use cell_ipc::{FixedText, PlacementRequest, PlanEvent, StartFrom, SupportMode, TablePose};
use cell_recording::LogOverrides;

use super::children::Supervised;

/// Options of `cell run`.
pub struct RunOptions {
    pub config: Option<PathBuf>,
    pub tasks: Option<PathBuf>,
    pub root: String,
    /// Give up on a task after this long.
    pub task_timeout: Duration,
    /// Sink flags over the cell file's [logging].
    pub log: LogOverrides,
    /// Print each task's progress as the planner reports it (`executing  NAME: 40 %`).
    pub progress: bool,
    /// Run only the executors of the cell's remote arms (`bridge.remote_arms`) and their
    /// bridge, for the planner's host to reach: the arms' host of a split cell. No tasks;
    /// runs until SIGINT/SIGTERM.
    pub arms_only: bool,
    /// After the task file's tasks, stay up until SIGINT/SIGTERM (a cell that ROS 2 or
    /// an operator drives).
    pub serve: bool,
}

/// What `cell run` did: one result per task, and lines about the recording.
pub struct RunReport {
    pub tasks: Vec<TaskResult>,
    /// Parts left in the hand by an aborted task that the cell put down.
    pub recoveries: usize,
    pub logging: Vec<String>,
}

/// What became of one task.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskResult {
    pub name: String,
    pub outcome: String,
    pub success: bool,
    pub regrasps: Option<u32>,
    pub plan_ms: Option<f64>,
    pub execution_s: Option<f64>,
    /// Final part pose error against the planned goal: (m, degrees).
    pub pose_error: Option<(f64, f64)>,
    /// Times it was run again after an abort (`[tasks] retries`).
    pub retries: u32,
}

pub(crate) struct Tracked {
    pub(crate) task: TaskConfig,
    pub(crate) arm: String,
    pub(crate) request: PlacementRequest,
    pub(crate) pending: Option<Pending<PlacementRequest, PlanEvent>>,
    pub(crate) result: Option<TaskResult>,
    pub(crate) planned: Option<PlanEvent>,
    pub(crate) started: Option<Instant>,
    /// Times it has been run again after an abort.
    pub(crate) retries: u32,
    /// Who handed it to the running cell (`<root>/tasks`); none for the task file's.
    pub(crate) submitter: Option<super::submitter::Submitter>,
}

impl Tracked {
    /// Task `task` on `arm` as `request`, queued.
    pub(crate) fn new(task: TaskConfig, arm: String, request: PlacementRequest) -> Self {
        Self {
            task,
            arm,
            request,
            pending: None,
            result: None,
            planned: None,
            started: None,
            retries: 0,
            submitter: None,
        }
    }

    /// Submitted and waiting for its terminal event.
    pub(crate) fn in_flight(&self) -> bool {
        self.pending.is_some() && self.result.is_none()
    }

    /// Ends the task; its open request is released for the next task.
    pub(crate) fn finish(&mut self, result: TaskResult) {
        self.result = Some(result);
        self.pending = None;
    }
}

pub(crate) fn placement_request(
    id: u64,
    arm: &str,
    task: &TaskConfig,
) -> anyhow::Result<PlacementRequest> {
    let pose = |p: &[f64; 4]| TablePose {
        x_m: p[0],
        y_m: p[1],
        yaw_rad: p[2],
        placement_id: p[3] as u32,
        _reserved: 0,
    };
    let support = match task.support.as_str() {
        "planar" => SupportMode::Planar,
        "pin" => SupportMode::Pin,
        _ => SupportMode::Mixed,
    };
    Ok(PlacementRequest {
        request_id: id,
        arm: FixedText::new(arm).context("arm name too long")?,
        object: FixedText::new(&task.object)
            .with_context(|| format!("task `{}`: object name or path too long", task.name))?,
        object_scale: task.scale,
        start: pose(&task.from.unwrap_or_default()),
        goal: pose(&task.to),
        support: support.code(),
        start_from: match task.from {
            Some(_) => StartFrom::Request,
            None => StartFrom::World,
        }
        .code(),
    })
}

pub(crate) const PLANNER: &str = "planner";

/// The outcome of a task that reached the task timeout starts so.
pub(crate) const TIMED_OUT: &str = "aborted: no result within";

/// The label of arm `arm`'s simulated robot controller.
pub(crate) fn robot_label(arm: &str) -> String {
    format!("egm-sim {arm}")
}

/// The label of arm `arm`'s simulated gripper.
pub(crate) fn gripper_label(arm: &str) -> String {
    format!("gripper-sim {arm}")
}

/// The tasks' results, each arm's last state, and how many held parts the cell put down.
pub(crate) type Supervision = (Vec<TaskResult>, Vec<Option<cell_ipc::JointState>>, usize);

/// What the supervision loop asks of where its tasks come from.
pub(crate) enum Next {
    Task(TaskConfig),
    /// None now; ask again on the next turn.
    Later,
    /// No more tasks will come.
    End,
}

/// A source of tasks, told what became of each: the task file of `cell run`, or the
/// soak's endless random tasks.
pub(crate) trait TaskFeed {
    /// The next task, given how many are queued or open.
    fn next(&mut self, unsettled: usize) -> Next;
    /// Once per turn of the loop, with the children as they are now.
    fn watch(&mut self, _processes: &[Supervised]) {}
    /// A task has its result.
    fn settled(&mut self, _result: &TaskResult) {}
}

/// The cell's `[tasks]` rules: how far from its goal a done task's part may rest (the
/// planner judges a completion by them, and the launcher checks its word), and how often
/// an aborted task runs again.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TaskRules {
    pub(crate) position_m: f64,
    pub(crate) angle_deg: f64,
    pub(crate) retries: u32,
}

/// The result of task `t` aborted for `why`, with what it got to.
pub(crate) fn aborted(t: &Tracked, why: &str) -> TaskResult {
    TaskResult {
        name: t.task.name.clone(),
        outcome: format!("aborted: {why}"),
        success: false,
        regrasps: t.planned.map(|p| p.regrasps),
        plan_ms: t.planned.map(|p| p.plan_time_s * 1e3),
        execution_s: t.started.map(|s| s.elapsed().as_secs_f64()),
        pose_error: None,
        retries: t.retries,
    }
}
