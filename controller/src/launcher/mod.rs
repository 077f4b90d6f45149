//! `cell run`: start the executors and the planner, submit the tasks, watch them, print a
//! summary, shut down cleanly. A child that dies is reported, restarted, and the task it
//! was serving is reported aborted; the remaining tasks go on.

pub mod children;
mod intake;
pub mod recording;
pub mod soak;
mod submitter;
mod supervise;
mod task_events;
mod tasks;

use std::time::Duration;

use anyhow::{Context, bail};
use cell_config::{Cell, TaskConfig, parse_tasks};
use cell_ipc::ServiceNames;
use cell_ipc::services;
use children::{Supervised, sibling};
use recording::LaunchRecording;
pub use task_events::{done_line, planned_line};
pub(crate) use tasks::{Next, TaskFeed};
use tasks::{PLANNER, gripper_label, robot_label};
pub use tasks::{RunOptions, RunReport, TaskResult};

/// Runs the tasks on the cell (or, with `arms_only`, serves the remote arms until
/// stopped).
pub fn run(options: &RunOptions) -> anyhow::Result<RunReport> {
    let cell = Cell::load(options.config.as_deref())?;
    let role = if options.arms_only {
        cell_certs::Role::Arms
    } else {
        cell_certs::Role::Planner
    };
    for warning in crate::cli::certs::check_before_start(&cell, role, &options.root)? {
        eprintln!("cell: warning: {warning}");
    }
    if options.arms_only {
        if cell.config.bridge.remote_arms.is_empty() {
            bail!(
                "--arms-only runs the cell's remote arms, but the cell file names none: list them in [bridge] remote_arms"
            );
        }
        return launch(options, &cell, &mut NoTasks);
    }
    let tasks = match &options.tasks {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read task file {}", path.display()))?;
            let file = path.display().to_string();
            if options.serve {
                cell_config::parse_tasks_or_none(&text, &file)?
            } else {
                parse_tasks(&text, &file)?
            }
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
    let mut list = TaskList(tasks.into_iter());
    if options.serve {
        return launch(options, &cell, &mut Serve(list));
    }
    launch(options, &cell, &mut list)
}

/// The arms whose executors run on this host, and the arms this host's supervision loop
/// watches (on the planner's host: all, the remote ones through the bridge).
fn arms_of_host(cell: &Cell, arms_only: bool) -> (Vec<String>, Vec<String>) {
    let remote = &cell.config.bridge.remote_arms;
    let (here, there): (Vec<String>, Vec<String>) = cell
        .arm_names()
        .into_iter()
        .partition(|a| remote.contains(a) == arms_only);
    if arms_only {
        (here.clone(), here)
    } else {
        (here.clone(), here.into_iter().chain(there).collect())
    }
}

/// Starts the cell's children, runs what `feed` gives on them, stops them.
pub(crate) fn launch(
    options: &RunOptions,
    cell: &Cell,
    feed: &mut dyn TaskFeed,
) -> anyhow::Result<RunReport> {
    let (local_arms, arm_names) = arms_of_host(cell, options.arms_only);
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
    let host = Host {
        arms: &local_arms,
        planner: !options.arms_only,
        bridge: (!cell.config.bridge.remote_arms.is_empty()).then_some(if options.arms_only {
            "arms"
        } else {
            "planner"
        }),
        ros: cell.config.ros.enabled && !options.arms_only,
    };
    let (mut processes, roles) = start_children(cell, &common, &recording, &host)?;
    let rules = tasks::TaskRules {
        position_m: cell.config.tasks.goal_tolerance_mm * 1e-3,
        angle_deg: cell.config.tasks.goal_tolerance_deg,
        retries: cell.config.tasks.retries,
    };
    let outcome = supervise::supervise(options, &arm_names, rules, feed, &mut processes);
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
    let (tasks, latest, recoveries) = outcome?;
    let runs: Vec<(String, u32)> = roles
        .into_iter()
        .zip(processes.iter().map(|p| p.restarts))
        .filter_map(|(role, restarts)| Some((role?, restarts)))
        .collect();
    let arms: Vec<(String, Option<cell_ipc::JointState>)> =
        arm_names.into_iter().zip(latest).collect();
    // Say how the pose errors above came about: measured, or true by construction.
    let measured = if cell.config.physics.enabled {
        "pose errors measured in the physics world (rapier3d): where each part came to rest"
    } else {
        "physics off ([physics] enabled = false): the part attaches by rule and stays where it is released, so the pose errors are not measured"
    };
    let mut logging = vec![measured.to_string()];
    logging.extend(recording.finish(&runs, &arms));
    Ok(RunReport {
        tasks,
        recoveries,
        logging,
    })
}

/// What runs on this host.
struct Host<'a> {
    /// Arms whose executors (and simulated controllers) run here.
    arms: &'a [String],
    planner: bool,
    /// The bridge's side (`planner` or `arms`) when the cell has remote arms.
    bridge: Option<&'static str>,
    /// The face towards ROS 2 (`[ros] enabled`), on the planner's host.
    ros: bool,
}

/// Label of the bridge child.
const BRIDGE: &str = "bridge";
/// Label of the ROS 2 face.
const ROS: &str = "cell-ros";

/// Starts the launch's children, each ready before the next: per arm of this host its
/// simulated robot controller (with EGM and `simulate_robot`) and its executor, then the
/// bridge, the ROS 2 face and the planner when this host has them. Returns them with the recording role of
/// each that logs.
fn start_children(
    cell: &Cell,
    common: &[String],
    recording: &LaunchRecording,
    host: &Host<'_>,
) -> anyhow::Result<(Vec<Supervised>, Vec<Option<String>>)> {
    let run_args = |role: &str| -> children::RunArgs {
        let (recording, role) = (recording.clone(), role.to_string());
        Box::new(move |restart| recording.child_args(&role, restart))
    };
    let egm = &cell.config.executor.egm;
    let over_egm = cell.config.executor.driver == "egm";
    let mut processes = Vec::new();
    let mut roles = Vec::new();
    for arm in host.arms {
        if over_egm && egm.simulate_robot {
            // egm-sim takes the cell file, not the service root.
            let sim_args: Vec<String> = ["--arm".to_string(), arm.clone()]
                .into_iter()
                .chain(config_args(common))
                .collect();
            processes.push(plain_child(
                &robot_label(arm),
                "egm-sim",
                sim_args,
                "streaming",
            )?);
            roles.push(None);
        }
        let g = &cell.config.gripper;
        if g.driver == "robotiq" && g.robotiq.simulate {
            // The gripper answers before its executor activates it; beside the cell it
            // takes the part from the executor's world (the service root).
            let sim_args: Vec<String> = ["--arm".to_string(), arm.clone()]
                .into_iter()
                .chain(common.iter().cloned())
                .collect();
            processes.push(plain_child(
                &gripper_label(arm),
                "gripper-sim",
                sim_args,
                "on Modbus",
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
    if let Some(side) = host.bridge {
        let args: Vec<String> = ["--side", side]
            .into_iter()
            .map(str::to_string)
            .chain(common.iter().cloned())
            .collect();
        processes.push(plain_child(BRIDGE, "cell-bridge", args, "bridge: serving")?);
        roles.push(None);
    }
    if host.ros {
        processes.push(plain_child(
            ROS,
            "cell-ros",
            common.to_vec(),
            "ros: serving",
        )?);
        roles.push(None);
    }
    if !host.planner {
        return Ok((processes, roles));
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

/// A child that logs nothing of its own, started from the sibling binary `program` and ready
/// when a stderr line contains `ready`.
fn plain_child(
    label: &str,
    program: &str,
    args: Vec<String>,
    ready: &'static str,
) -> anyhow::Result<Supervised> {
    Supervised::spawn(
        label,
        sibling(program)?,
        args,
        Box::new(|_| Vec::new()),
        ready,
        Some(READY_WITHIN),
    )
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

/// `cell run --arms-only`: no tasks; the loop serves until SIGINT/SIGTERM.
struct NoTasks;

impl TaskFeed for NoTasks {
    fn next(&mut self, _unsettled: usize) -> Next {
        Next::Later
    }
}

/// `cell run --serve`: the task list, then the loop serves until SIGINT/SIGTERM.
struct Serve(TaskList);

impl TaskFeed for Serve {
    fn next(&mut self, unsettled: usize) -> Next {
        match self.0.next(unsettled) {
            Next::End => Next::Later,
            next => next,
        }
    }
}

/// `cell run`'s task list, all queued at once.
struct TaskList(std::vec::IntoIter<TaskConfig>);

impl TaskFeed for TaskList {
    fn next(&mut self, _unsettled: usize) -> Next {
        self.0.next().map_or(Next::End, Next::Task)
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
            format!("{:.3} mm {:.2}°", m * 1e3, deg)
        });
        out.push_str(&format!(
            "{:<24} {:>8} {:>9} {:>10} {:>14}  {}\n",
            r.name,
            r.regrasps.map_or("-".to_string(), |n| n.to_string()),
            opt(r.plan_ms, 1),
            opt(r.execution_s, 1),
            error,
            match r.retries {
                0 => r.outcome.clone(),
                1 => format!("{} (after 1 retry)", r.outcome),
                n => format!("{} (after {n} retries)", r.outcome),
            }
        ));
    }
    let ok = results.iter().filter(|r| r.success).count();
    out.push_str(&format!("{ok} of {} tasks succeeded", results.len()));
    let retries: u32 = results.iter().map(|r| r.retries).sum();
    if retries + report.recoveries as u32 > 0 {
        out.push_str(&format!(
            "\n{retries} retries, {} held part(s) put down by the cell",
            report.recoveries
        ));
    }
    for line in &report.logging {
        out.push('\n');
        out.push_str(line);
    }
    out
}
