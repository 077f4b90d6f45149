//! Watching a running cell: submitting tasks as the service allows, following each
//! task's plan events, restarting a child that died and resetting its robot, and
//! reporting the task it was serving aborted.

use std::time::{Duration, Instant};

use anyhow::Context;
use cell_ipc::services::{self, Pending, RequestClient, StateSubscriber, create_node};
use cell_ipc::{
    CancelAck, CancelOutcome, CancelRequest, CommandKind, ExecutorCommand, FailureReason,
    PlacementRequest, PlanEvent, RECOVERY_PLAN_IDS, REST_PLAN_IDS, ServiceNames,
};

use super::children::Supervised;
use super::intake;
use super::task_events::poll_task;
use super::tasks::{
    Next, PLANNER, RunOptions, Supervision, TIMED_OUT, TaskFeed, TaskResult, TaskRules, Tracked,
    aborted, gripper_label, placement_request, robot_label,
};

pub(super) fn supervise(
    options: &RunOptions,
    arm_names: &[String],
    rules: TaskRules,
    feed: &mut dyn TaskFeed,
    processes: &mut [Supervised],
) -> anyhow::Result<Supervision> {
    let names = ServiceNames::new(&options.root);
    let node = create_node(&names.node("launcher"))?;
    let client = services::plan_client(&node, &names)?;
    let cancels = services::cancel_server(&node, &names)?;
    let intake = services::task_server(&node, &names)?;
    let states: Vec<StateSubscriber> = arm_names
        .iter()
        .map(|a| services::state_subscriber(&node, &names, a))
        .collect::<Result<_, _>>()?;
    let commands: Vec<RequestClient<ExecutorCommand, cell_ipc::CommandAck>> = arm_names
        .iter()
        .map(|a| services::command_client(&node, &names, a))
        .collect::<Result<_, _>>()?;
    let mut cell = Watched {
        arm_names,
        latest: vec![None; arm_names.len()],
        resets: Vec::new(),
        recovered: Vec::new(),
    };
    let mut tracked: Vec<Tracked> = Vec::new();
    let mut settled: Vec<(u64, TaskResult)> = Vec::new();
    // Request ids are plan ids on the executors, and an executor on another host outlives
    // this run and remembers the plans it finished or ended by id: start past any earlier
    // run's (microseconds since the epoch).
    let mut next_id = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(1, |d| d.as_micros() as u64);
    let mut feed_open = true;
    // Any event of any task: unplanned tasks wait in the planner's queue, and time out only
    // when the whole cell has gone quiet for the task timeout.
    let mut last_activity = Instant::now();
    while feed_open || !tracked.is_empty() {
        if feed_open {
            feed_open = take_tasks(feed, &mut tracked, arm_names, &mut next_id)?;
        }
        let closed = (!feed_open).then_some(
            "the cell takes no more tasks: it is ending (a cell that `cell run --serve` started takes tasks until it is stopped)",
        );
        intake::take_submissions(&intake, &mut tracked, arm_names, &mut next_id, closed)?;
        submit_more(&mut tracked, &client)?;
        serve_cancels(&cancels, &mut tracked, &settled)?;
        if node.wait(Duration::from_millis(10)).is_err() {
            stop_on_interrupt(&commands, &mut tracked);
            feed_open = false;
        }
        cell.read_states(&states)?;
        for p in processes.iter_mut() {
            cell.watch_child(p, &mut tracked, &client)?;
        }
        let latest = &cell.latest;
        cell.resets
            .retain_mut(|r| !r.serve(&commands[r.arm], &arm_names[r.arm], latest[r.arm]));
        feed.watch(processes);
        for t in tracked.iter_mut().filter(|t| t.in_flight()) {
            if poll_task(t, options.progress, rules, &mut next_id)? {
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
        intake::tell_submitters(&intake, &mut tracked);
        for mut t in tracked.extract_if(.., |t| t.result.is_some()) {
            let result = t.result.take().expect("extracted for its result");
            if let Some(submitter) = t.submitter.take() {
                submitter.settled(&intake, result.success, result.retries, &result.outcome);
            }
            feed.settled(&result);
            settled.push((t.request.request_id, result));
        }
    }
    settled.sort_by_key(|(id, _)| *id);
    let tasks = settled.into_iter().map(|(_, r)| r).collect();
    Ok((tasks, cell.latest, cell.recovered.len()))
}

/// Takes the tasks the feed has now; false once it says no more will come.
fn take_tasks(
    feed: &mut dyn TaskFeed,
    tracked: &mut Vec<Tracked>,
    arm_names: &[String],
    next_id: &mut u64,
) -> anyhow::Result<bool> {
    loop {
        match feed.next(tracked.len()) {
            Next::Task(task) => {
                let arm = task.arm.clone().unwrap_or_else(|| arm_names[0].clone());
                let request = placement_request(*next_id, &arm, &task)?;
                *next_id += 1;
                tracked.push(Tracked::new(task, arm, request));
            }
            Next::Later => return Ok(true),
            Next::End => return Ok(false),
        }
    }
}

/// SIGINT/SIGTERM: every arm is stopped, and every open task ends `interrupted`.
fn stop_on_interrupt(
    commands: &[RequestClient<ExecutorCommand, cell_ipc::CommandAck>],
    tracked: &mut [Tracked],
) {
    eprintln!("cell: interrupted: stopping the arms");
    for (i, c) in commands.iter().enumerate() {
        let _ = c.send(&ExecutorCommand::from_cell(i as u64, CommandKind::Stop));
    }
    std::thread::sleep(Duration::from_millis(1500));
    for t in tracked.iter_mut().filter(|t| t.result.is_none()) {
        let result = aborted(t, "interrupted");
        t.finish(result);
    }
}

/// What the loop keeps of the arms: each one's latest state, the resets owed to arms
/// whose robot or gripper came back, and the held parts the cell put down.
struct Watched<'a> {
    arm_names: &'a [String],
    latest: Vec<Option<cell_ipc::JointState>>,
    resets: Vec<RobotReset>,
    recovered: Vec<u64>,
}

impl Watched<'_> {
    /// Each arm's newest state; a put-down of the cell's own counted once.
    fn read_states(&mut self, states: &[StateSubscriber]) -> anyhow::Result<()> {
        for (i, s) in states.iter().enumerate() {
            if let Some(sample) = s.latest()? {
                let state = *sample.payload();
                // The cell's own plans (a held part put down) finish under ids of their own;
                // a plan brought to rest on its path is not a part put down.
                let done = state.last_completed_plan_id;
                let put_down = done & RECOVERY_PLAN_IDS != 0 && done & REST_PLAN_IDS == 0;
                if put_down && !self.recovered.contains(&done) {
                    self.recovered.push(done);
                }
                self.latest[i] = Some(state);
            }
        }
        Ok(())
    }

    /// A child that died is restarted (a robot controller where its arm stands, after a
    /// reboot's wait; a gripper after its power-up) and its arm is reset once it is back.
    fn watch_child(
        &mut self,
        p: &mut Supervised,
        tracked: &mut [Tracked],
        client: &RequestClient<PlacementRequest, PlanEvent>,
    ) -> anyhow::Result<()> {
        p.pump();
        let Some(how) = p.died() else {
            return Ok(());
        };
        let arm_names = self.arm_names;
        let robot = arm_names.iter().position(|a| p.label == robot_label(a));
        let gripper = arm_names.iter().position(|a| p.label == gripper_label(a));
        let restart = match robot {
            // A controller takes a while to come back, and comes back where its
            // arm stands: the executor meanwhile sees it gone.
            Some(arm) => Restart {
                after: ROBOT_REBOOT,
                extra: self.latest[arm].map_or_else(Vec::new, |s| {
                    let q: Vec<String> = s.positions_rad.iter().map(|q| q.to_string()).collect();
                    vec!["--initial-joints".to_string(), q.join(",")]
                }),
            },
            // A gripper takes a while to power up again: its arm sees it silent.
            None if gripper.is_some() => Restart {
                after: GRIPPER_POWER_UP,
                extra: Vec::new(),
            },
            None => Restart::default(),
        };
        handle_death(p, &how, tracked, client, restart)?;
        if let Some(arm) = robot {
            self.resets
                .push(RobotReset::new(arm, "its robot controller is back"));
        }
        if let Some(arm) = gripper {
            // The executor faulted gripper_silent; a reset activates the gripper
            // anew once it answers.
            self.resets
                .push(RobotReset::new(arm, "its gripper is re-activated"));
        }
        Ok(())
    }
}

/// An arm to reset once its restarted robot controller is heard from: its executor
/// faulted (`robot_silent`) when the controller went, and refuses a reset until it is back.
struct RobotReset {
    arm: usize,
    /// Said when the reset took.
    back: &'static str,
    pending: Option<Pending<ExecutorCommand, cell_ipc::CommandAck>>,
    next_try: Instant,
    until: Instant,
    sequence: u64,
}

impl RobotReset {
    fn new(arm: usize, back: &'static str) -> Self {
        Self {
            arm,
            back,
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
                    eprintln!("cell: {arm} reset: {}", self.back);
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
                .send(&ExecutorCommand::from_cell(
                    self.sequence,
                    CommandKind::Reset,
                ))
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

/// Answers `cell cancel TASK`: the first unfinished task of that name is given up. One
/// that had not started leaves the queue (the planner drops a request whose client let it
/// go); one that runs ends here, and the planner, seeing its request let go, stops the arm
/// on its path.
fn serve_cancels(
    cancels: &services::RequestServer<CancelRequest, CancelAck>,
    tracked: &mut [Tracked],
    settled: &[(u64, TaskResult)],
) -> anyhow::Result<()> {
    while let Some(request) = cancels.receive()? {
        let ack = match request.payload().validate() {
            Err(e) => CancelAck::new(CancelOutcome::Unknown, &e.to_string()),
            Ok(name) => cancel_task(tracked, settled, name),
        };
        cancels.respond(&request, &ack)?;
    }
    Ok(())
}

fn cancel_task(tracked: &mut [Tracked], settled: &[(u64, TaskResult)], name: &str) -> CancelAck {
    let Some(t) = tracked
        .iter_mut()
        .find(|t| t.task.name == name && t.result.is_none())
    else {
        if let Some((_, done)) = settled.iter().rev().find(|(_, r)| r.name == name) {
            let outcome = &done.outcome;
            return CancelAck::new(
                CancelOutcome::Finished,
                &format!("task `{name}` has already ended: {outcome}"),
            );
        }
        let names: Vec<&str> = tracked
            .iter()
            .filter(|t| t.result.is_none())
            .map(|t| t.task.name.as_str())
            .collect();
        return CancelAck::new(
            CancelOutcome::Unknown,
            &format!(
                "no task `{name}` in this run; queued or running: {}",
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            ),
        );
    };
    let running = t.planned.is_some();
    let (outcome, said) = if running {
        (
            CancelOutcome::Stopped,
            "cancelled; its arm stops on its path",
        )
    } else {
        (CancelOutcome::Dequeued, "cancelled before it started")
    };
    println!("cancelled  {name}: {said}");
    let mut result = aborted(t, "");
    result.outcome = if running {
        "cancelled (stopped on its path)".into()
    } else {
        "cancelled (never started)".into()
    };
    t.finish(result);
    CancelAck::new(outcome, &format!("task `{name}` {said}"))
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

/// How long a restarted gripper-sim stays away, as a power-cycled gripper would.
const GRIPPER_POWER_UP: Duration = Duration::from_millis(1000);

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
