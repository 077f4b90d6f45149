//! `cell run`: start the executors and the planner, submit the tasks, watch them, print a
//! summary, shut down cleanly. A child that dies is reported, restarted, and the task it
//! was serving is reported aborted; the remaining tasks go on.

pub mod children;
pub mod recording;
pub mod soak;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use cell_config::{Cell, TaskConfig, parse_tasks};
use cell_ipc::services::{self, Pending, RequestClient, StateSubscriber, create_node};
use cell_ipc::{
    CommandKind, ExecutorCommand, FailureReason, FixedText, PlacementRequest, PlanEvent,
    PlanEventKind, ServiceNames, SupportMode, TablePose,
};
use cell_recording::LogOverrides;
use children::{Supervised, sibling};
use recording::LaunchRecording;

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
}

/// What `cell run` did: one result per task, and lines about the recording.
pub struct RunReport {
    pub tasks: Vec<TaskResult>,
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
}

struct Tracked {
    task: TaskConfig,
    arm: String,
    request: PlacementRequest,
    pending: Option<Pending<PlacementRequest, PlanEvent>>,
    result: Option<TaskResult>,
    planned: Option<PlanEvent>,
    started: Option<Instant>,
}

impl Tracked {
    /// Submitted and waiting for its terminal event.
    fn in_flight(&self) -> bool {
        self.pending.is_some() && self.result.is_none()
    }

    /// Ends the task; its open request is released for the next task.
    fn finish(&mut self, result: TaskResult) {
        self.result = Some(result);
        self.pending = None;
    }
}

fn placement_request(id: u64, arm: &str, task: &TaskConfig) -> anyhow::Result<PlacementRequest> {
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
        start: pose(&task.from),
        goal: pose(&task.to),
        support: support.code(),
        _reserved: 0,
    })
}

/// Runs the tasks on the cell.
pub fn run(options: &RunOptions) -> anyhow::Result<RunReport> {
    let cell = Cell::load(options.config.as_deref())?;
    let tasks = match &options.tasks {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read task file {}", path.display()))?;
            parse_tasks(&text, &path.display().to_string())?
        }
        None => parse_tasks(cell_config::DEFAULT_TASKS_TOML, "<embedded tasks.toml>")?,
    };
    let arm_names = cell.arm_names();
    for t in &tasks {
        if let Some(arm) = &t.arm
            && !arm_names.contains(arm)
        {
            bail!(
                "task `{}` names arm `{arm}`, but the cell's arms are {}",
                t.name,
                arm_names.join(", ")
            );
        }
    }
    launch(options, &cell, &mut TaskList(tasks.into_iter()))
}

/// Starts the cell's children, runs what `feed` gives on them, stops them.
pub(crate) fn launch(
    options: &RunOptions,
    cell: &Cell,
    feed: &mut dyn TaskFeed,
) -> anyhow::Result<RunReport> {
    let arm_names = cell.arm_names();
    // Arms in each other's way would collide before the first task: refuse the cell.
    let robot = cell_robot::RobotModel::for_cell(cell).context("loading the robot model")?;
    if let Some(problem) = cell_robot::arms_in_each_others_way(&cell.config, &robot) {
        bail!("{problem}");
    }
    let mut common = vec!["--root".to_string(), options.root.clone()];
    if let Some(config) = &options.config {
        common.extend(["--config".to_string(), config.display().to_string()]);
    }
    // One cell per root: refuse before starting anything that would collide.
    services::claim_root(&ServiceNames::new(&options.root), &[])?;
    // Before any node of ours exists (creating one would clean silently): say what a
    // cell that died without cleaning up left behind, and remove it.
    let dead = services::remove_dead_nodes()?;
    if dead > 0 {
        eprintln!(
            "cell: removed the shared-memory resources of {dead} iceoryx2 node(s) whose processes died without cleaning up"
        );
    }
    let recording = LaunchRecording::start(&cell.config.logging, &options.log, &options.root)?;
    let (mut processes, roles) = start_children(cell, &common, &recording)?;
    let outcome = supervise(options, &arm_names, feed, &mut processes);
    for p in processes.iter_mut().rev() {
        match p.terminate() {
            Some(status) if status.success() => {}
            Some(status) => eprintln!(
                "cell: {} {} at shutdown",
                p.label,
                children::describe(status)
            ),
            None => eprintln!("cell: {} could not be stopped", p.label),
        }
    }
    let (tasks, latest) = outcome?;
    let runs: Vec<(String, u32)> = roles
        .into_iter()
        .zip(processes.iter().map(|p| p.restarts))
        .filter_map(|(role, restarts)| Some((role?, restarts)))
        .collect();
    let arms: Vec<(String, Option<cell_ipc::JointState>)> =
        arm_names.into_iter().zip(latest).collect();
    Ok(RunReport {
        tasks,
        logging: recording.finish(&runs, &arms),
    })
}

const PLANNER: &str = "planner";

/// The outcome of a task that reached the task timeout starts so.
pub(crate) const TIMED_OUT: &str = "aborted: no result within";

/// The label of arm `arm`'s simulated robot controller.
fn robot_label(arm: &str) -> String {
    format!("egm-sim {arm}")
}

/// Starts the launch's children, each ready before the next: per arm its simulated robot
/// controller (with EGM and `simulate_robot`) and its executor, then the planner. Returns
/// them with the recording role of each that logs.
fn start_children(
    cell: &Cell,
    common: &[String],
    recording: &LaunchRecording,
) -> anyhow::Result<(Vec<Supervised>, Vec<Option<String>>)> {
    let run_args = |role: &str| -> children::RunArgs {
        let (recording, role) = (recording.clone(), role.to_string());
        Box::new(move |restart| recording.child_args(&role, restart))
    };
    let egm = &cell.config.executor.egm;
    let over_egm = cell.config.executor.driver == "egm";
    let mut processes = Vec::new();
    let mut roles = Vec::new();
    for arm in cell.arm_names() {
        if over_egm && egm.simulate_robot {
            // egm-sim takes the cell file, not the service root.
            let sim_args: Vec<String> = ["--arm".to_string(), arm.clone()]
                .into_iter()
                .chain(config_args(common))
                .collect();
            processes.push(Supervised::spawn(
                &robot_label(&arm),
                sibling("egm-sim")?,
                sim_args,
                Box::new(|_| Vec::new()),
                "streaming",
                Some(READY_WITHIN),
            )?);
            roles.push(None);
        }
        let role = format!("executor-{arm}");
        let mut args = vec!["--arm".to_string(), arm.clone()];
        args.extend(common.iter().cloned());
        // A real controller is there when its operator starts it: wait for it as long
        // as it takes (the executor says what it waits for).
        let ready_within = (!over_egm || egm.simulate_robot).then_some(READY_WITHIN);
        processes.push(Supervised::spawn(
            &format!("executor {arm}"),
            sibling("executor")?,
            args,
            run_args(&role),
            "ready",
            ready_within,
        )?);
        roles.push(Some(role));
    }
    let mut planner_args = vec!["serve".to_string()];
    planner_args.extend(common.iter().cloned());
    processes.push(Supervised::spawn(
        PLANNER,
        sibling("planner")?,
        planner_args,
        run_args(PLANNER),
        "serving",
        Some(READY_WITHIN),
    )?);
    roles.push(Some(PLANNER.to_string()));
    Ok((processes, roles))
}

/// A child that is not ready this long after its start has failed to start.
const READY_WITHIN: Duration = Duration::from_secs(30);

/// `--config FILE` of the common arguments, if there.
fn config_args(common: &[String]) -> Vec<String> {
    common
        .windows(2)
        .find(|w| w[0] == "--config")
        .map(|w| w.to_vec())
        .unwrap_or_default()
}

type Supervision = (Vec<TaskResult>, Vec<Option<cell_ipc::JointState>>);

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

/// `cell run`'s task list, all queued at once.
struct TaskList(std::vec::IntoIter<TaskConfig>);

impl TaskFeed for TaskList {
    fn next(&mut self, _unsettled: usize) -> Next {
        self.0.next().map_or(Next::End, Next::Task)
    }
}

fn supervise(
    options: &RunOptions,
    arm_names: &[String],
    feed: &mut dyn TaskFeed,
    processes: &mut [Supervised],
) -> anyhow::Result<Supervision> {
    let names = ServiceNames::new(&options.root);
    let node = create_node(&names.node("launcher"))?;
    let client = services::plan_client(&node, &names)?;
    let states: Vec<StateSubscriber> = arm_names
        .iter()
        .map(|a| services::state_subscriber(&node, &names, a))
        .collect::<Result<_, _>>()?;
    let commands: Vec<RequestClient<ExecutorCommand, cell_ipc::CommandAck>> = arm_names
        .iter()
        .map(|a| services::command_client(&node, &names, a))
        .collect::<Result<_, _>>()?;
    let mut latest: Vec<Option<cell_ipc::JointState>> = vec![None; arm_names.len()];
    let mut tracked: Vec<Tracked> = Vec::new();
    let mut resets: Vec<RobotReset> = Vec::new();
    let mut settled: Vec<(u64, TaskResult)> = Vec::new();
    let mut next_id = 1;
    let mut feed_open = true;
    // Any event of any task: unplanned tasks wait in the planner's queue, and time out only
    // when the whole cell has gone quiet for the task timeout.
    let mut last_activity = Instant::now();
    while feed_open || !tracked.is_empty() {
        while feed_open {
            match feed.next(tracked.len()) {
                Next::Task(task) => {
                    let arm = task.arm.clone().unwrap_or_else(|| arm_names[0].clone());
                    let request = placement_request(next_id, &arm, &task)?;
                    next_id += 1;
                    tracked.push(Tracked {
                        task,
                        arm,
                        request,
                        pending: None,
                        result: None,
                        planned: None,
                        started: None,
                    });
                }
                Next::Later => break,
                Next::End => feed_open = false,
            }
        }
        submit_more(&mut tracked, &client)?;
        if node.wait(Duration::from_millis(10)).is_err() {
            eprintln!("cell: interrupted: stopping the arms");
            for (i, c) in commands.iter().enumerate() {
                let _ = c.send(&ExecutorCommand::new(i as u64, CommandKind::Stop));
            }
            std::thread::sleep(Duration::from_millis(1500));
            for t in tracked.iter_mut().filter(|t| t.result.is_none()) {
                let result = aborted(t, "interrupted");
                t.finish(result);
            }
            feed_open = false;
        }
        for (i, s) in states.iter().enumerate() {
            if let Some(sample) = s.latest()? {
                latest[i] = Some(*sample.payload());
            }
        }
        for p in processes.iter_mut() {
            p.pump();
            if let Some(how) = p.died() {
                let robot = arm_names.iter().position(|a| p.label == robot_label(a));
                let restart = match robot {
                    // A controller takes a while to come back, and comes back where its
                    // arm stands: the executor meanwhile sees it gone.
                    Some(arm) => Restart {
                        after: ROBOT_REBOOT,
                        extra: latest[arm].map_or_else(Vec::new, |s| {
                            let q: Vec<String> =
                                s.positions_rad.iter().map(|q| q.to_string()).collect();
                            vec!["--initial-joints".to_string(), q.join(",")]
                        }),
                    },
                    None => Restart::default(),
                };
                handle_death(p, &how, &mut tracked, &client, restart)?;
                if let Some(arm) = robot {
                    resets.push(RobotReset::new(arm));
                }
            }
        }
        resets.retain_mut(|r| !r.serve(&commands[r.arm], &arm_names[r.arm], latest[r.arm]));
        feed.watch(processes);
        for t in tracked.iter_mut().filter(|t| t.in_flight()) {
            if poll_task(t, options.progress)? {
                last_activity = Instant::now();
            }
            let waited = match t.started {
                Some(started) => started.elapsed(),
                None => last_activity.elapsed(),
            };
            if t.result.is_none() && waited > options.task_timeout {
                let mut result = aborted(t, "");
                result.outcome = format!("{TIMED_OUT} {} s", options.task_timeout.as_secs());
                t.finish(result);
            }
        }
        for t in tracked.extract_if(.., |t| t.result.is_some()) {
            let result = t.result.expect("extracted for its result");
            feed.settled(&result);
            settled.push((t.request.request_id, result));
        }
    }
    settled.sort_by_key(|(id, _)| *id);
    Ok((settled.into_iter().map(|(_, r)| r).collect(), latest))
}

/// An arm to reset once its restarted robot controller is heard from: its executor
/// faulted (`robot_silent`) when the controller went, and refuses a reset until it is back.
struct RobotReset {
    arm: usize,
    pending: Option<Pending<ExecutorCommand, cell_ipc::CommandAck>>,
    next_try: Instant,
    until: Instant,
    sequence: u64,
}

impl RobotReset {
    fn new(arm: usize) -> Self {
        Self {
            arm,
            pending: None,
            next_try: Instant::now(),
            until: Instant::now() + Duration::from_secs(10),
            sequence: 0,
        }
    }

    /// Sends the reset, or takes its answer; true when done with (reset, not needed, or
    /// given up). Only a faulted arm is reset: one that never noticed is left alone.
    fn serve(
        &mut self,
        commands: &RequestClient<ExecutorCommand, cell_ipc::CommandAck>,
        arm: &str,
        state: Option<cell_ipc::JointState>,
    ) -> bool {
        let faulted = state.is_some_and(|s| s.mode == cell_ipc::ExecutorMode::Fault.code());
        if self.pending.is_none() && !faulted {
            return Instant::now() > self.until;
        }
        if let Some(pending) = &self.pending {
            match pending.receive() {
                Ok(Some(ack)) if ack.payload().accepted == 1 => {
                    eprintln!("cell: {arm} reset: its robot controller is back");
                    return true;
                }
                Ok(Some(ack)) => {
                    if Instant::now() > self.until {
                        eprintln!(
                            "cell: {arm} could not be reset: {}",
                            ack.payload().text.to_display()
                        );
                        return true;
                    }
                    self.pending = None;
                    self.next_try = Instant::now() + Duration::from_millis(200);
                }
                Ok(None) => {}
                Err(_) => self.pending = None,
            }
            return false;
        }
        if Instant::now() >= self.next_try {
            self.sequence += 1;
            self.pending = commands
                .send(&ExecutorCommand::new(self.sequence, CommandKind::Reset))
                .ok();
            self.next_try = Instant::now() + Duration::from_millis(500);
        }
        false
    }
}

/// Submits tasks in order while fewer than the plan service's window are open: a task
/// list of any length runs through a bounded number of open requests.
fn submit_more(
    tracked: &mut [Tracked],
    client: &RequestClient<PlacementRequest, PlanEvent>,
) -> anyhow::Result<()> {
    let open = tracked.iter().filter(|t| t.in_flight()).count();
    let room = services::MAX_OPEN_PLAN_REQUESTS.saturating_sub(open);
    for t in tracked
        .iter_mut()
        .filter(|t| t.pending.is_none() && t.result.is_none())
        .take(room)
    {
        t.pending = Some(client.send(&t.request)?);
        println!("submitted  {}", t.task.name);
    }
    Ok(())
}

fn aborted(t: &Tracked, why: &str) -> TaskResult {
    TaskResult {
        name: t.task.name.clone(),
        outcome: format!("aborted: {why}"),
        success: false,
        regrasps: t.planned.map(|p| p.regrasps),
        plan_ms: t.planned.map(|p| p.plan_time_s * 1e3),
        execution_s: t.started.map(|s| s.elapsed().as_secs_f64()),
        pose_error: None,
    }
}

/// How a dead child is started again.
#[derive(Default)]
struct Restart {
    after: Duration,
    /// Arguments of this run only.
    extra: Vec<String>,
}

/// How long a simulated robot controller takes to come back after it died.
const ROBOT_REBOOT: Duration = Duration::from_millis(500);

fn handle_death(
    p: &mut Supervised,
    how: &str,
    tracked: &mut [Tracked],
    client: &RequestClient<PlacementRequest, PlanEvent>,
    restart: Restart,
) -> anyhow::Result<()> {
    let serving: Vec<&str> = tracked
        .iter()
        .filter(|t| t.result.is_none() && t.planned.is_some())
        .map(|t| t.task.name.as_str())
        .collect();
    eprintln!(
        "cell: {} (pid {}) {how} while {}",
        p.label,
        p.pid(),
        if serving.is_empty() {
            "idle".to_string()
        } else {
            format!("serving {}", serving.join(", "))
        }
    );
    // The dead child's ports stay in shared memory until someone removes them; readers
    // would keep getting its last state beside the new child's.
    match services::remove_dead_nodes() {
        Ok(n) if n > 0 => eprintln!("cell: removed what {n} dead iceoryx2 node(s) left behind"),
        Ok(_) => {}
        Err(e) => eprintln!("cell: warning: {e}"),
    }
    std::thread::sleep(restart.after);
    p.restart(&restart.extra)
        .with_context(|| format!("restarting {}", p.label))?;
    eprintln!("cell: {} restarted", p.label);
    let planner_died = p.label == PLANNER;
    for t in tracked.iter_mut().filter(|t| t.in_flight()) {
        let affected = planner_died || p.label == format!("executor {}", t.arm);
        if !affected {
            continue;
        }
        if t.planned.is_some() {
            let mut result = aborted(t, &format!("{} {how}", p.label));
            if !planner_died {
                result.outcome = format!("aborted: {}", FailureReason::ExecutorGone.name());
            }
            t.finish(result);
        } else if planner_died {
            // Never planned: the new planner takes it.
            t.pending = Some(client.send(&t.request)?);
        }
    }
    Ok(())
}

/// Takes the task's new events; true when there was one.
fn poll_task(t: &mut Tracked, progress: bool) -> anyhow::Result<bool> {
    let mut heard = false;
    loop {
        let Some(pending) = &t.pending else {
            return Ok(heard);
        };
        let Some(response) = pending.receive()? else {
            return Ok(heard);
        };
        heard = true;
        let event = *response.payload();
        let Ok((kind, reason)) = event.validate() else {
            continue;
        };
        match kind {
            PlanEventKind::Accepted => {}
            PlanEventKind::Planned => {
                println!(
                    "planned    {}: {} regrasp(s), {:.1} ms planning, {:.1} s of motion in {} segments",
                    t.task.name,
                    event.regrasps,
                    event.plan_time_s * 1e3,
                    event.duration_s,
                    event.segments
                );
                t.planned = Some(event);
                t.started = Some(Instant::now());
            }
            PlanEventKind::Executing if progress => println!(
                "executing  {}: {:.0} %",
                t.task.name,
                (event.progress * 100.0).max(0.0)
            ),
            PlanEventKind::Executing => {}
            PlanEventKind::Done => {
                // Where the executor had the part when it completed the plan: by now the
                // arm's state may show the next task's part.
                let error =
                    event.part_goal.to_isometry().inverse() * event.part_final.to_isometry();
                let pose_error = Some((
                    error.translation.vector.norm(),
                    error.rotation.angle().to_degrees(),
                ));
                println!("done       {}", t.task.name);
                t.finish(TaskResult {
                    name: t.task.name.clone(),
                    outcome: "done".into(),
                    success: pose_error.is_some_and(|(m, deg)| m < 1e-3 && deg < 1.0),
                    regrasps: t.planned.map(|p| p.regrasps),
                    plan_ms: t.planned.map(|p| p.plan_time_s * 1e3),
                    execution_s: t.started.map(|s| s.elapsed().as_secs_f64()),
                    pose_error,
                });
                return Ok(true);
            }
            PlanEventKind::Failed | PlanEventKind::Aborted => {
                let verb = if kind == PlanEventKind::Failed {
                    "failed"
                } else {
                    "aborted"
                };
                println!(
                    "{verb:<10} {}: {} ({})",
                    t.task.name,
                    reason.name(),
                    event.text.to_display()
                );
                let mut result = aborted(
                    t,
                    &format!("{} — {}", reason.name(), event.text.to_display()),
                );
                result.outcome = format!("{verb}: {}", reason.name());
                t.finish(result);
                return Ok(true);
            }
        }
    }
}

/// The summary table, then the recording lines.
pub fn summary(report: &RunReport) -> String {
    let results = &report.tasks;
    let mut out = format!(
        "{:<24} {:>8} {:>9} {:>10} {:>14}  {}\n",
        "task", "regrasps", "plan ms", "exec s", "pose error", "result"
    );
    for r in results {
        let opt =
            |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |v| format!("{v:.digits$}"));
        let error = r.pose_error.map_or("-".to_string(), |(m, deg)| {
            format!("{:.2} mm {:.2}°", m * 1e3, deg)
        });
        out.push_str(&format!(
            "{:<24} {:>8} {:>9} {:>10} {:>14}  {}\n",
            r.name,
            r.regrasps.map_or("-".to_string(), |n| n.to_string()),
            opt(r.plan_ms, 1),
            opt(r.execution_s, 1),
            error,
            r.outcome
        ));
    }
    let ok = results.iter().filter(|r| r.success).count();
    out.push_str(&format!("{ok} of {} tasks succeeded", results.len()));
    for line in &report.logging {
        out.push('\n');
        out.push_str(line);
    }
    out
}
