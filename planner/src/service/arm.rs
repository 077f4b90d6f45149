//! One arm as the planner serves it, a small state machine a loop turn at a time
//! ([`Arm::service`]): take the executor's state, drop what clients cancelled, route the
//! worker's news ([`super::planned`]), watch the link and the executor ([`super::watch`]),
//! then either advance the running plan ([`super::stream`]) or, with none, put a held part
//! down ([`super::recovery`]) or start the next request. A plan ends done or failed by its
//! goal check ([`super::goal`]), aborted with why, or brought to rest on its path
//! ([`super::rest`]). Called by [`super::serve`].

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use cell_config::CellConfig;
use cell_ipc::services::{self, RequestClient, StateSubscriber};
use cell_ipc::{
    ExecutorMode, FailureReason, JointState, PartStatus, PlanEvent, PlanEventKind, SegmentAck,
    ServiceNames, TrajectorySegment,
};
use cell_robot::RobotModel;
use iceoryx2::node::Node;

use super::events::{self, PlanServer, Request, end_with_failure, event, recovery_note};
use super::execution::{Execution, Planning};
use super::goal::{self, GoalTolerance};
use super::stream::{self, Step, Streaming, Then};
use super::watch::{EXECUTOR_TIMEOUT, RemoteLink, process_alive};
use super::worker::{self, Job, Worker};
use super::{rest, world};
use crate::plan::{BlockMoves, RequestPlanner};
use crate::viz::{Level, PlanLog};

pub(super) struct Arm {
    pub(super) name: String,
    /// For an arm on another host (`bridge.remote_arms`): its link.
    link: Option<RemoteLink>,
    trajectory: RequestClient<TrajectorySegment, SegmentAck>,
    commands: RequestClient<cell_ipc::ExecutorCommand, cell_ipc::CommandAck>,
    reset_sent: Option<Instant>,
    /// Since when the arm has been faulted with requests waiting for it.
    faulted_since: Option<Instant>,
    /// Since when the next task, which starts from the world state, has waited for its
    /// part to come to rest.
    part_moving_since: Option<Instant>,
    /// A put-down of the part the hand holds has been tried since it was last found held.
    recovery_tried: bool,
    state: StateSubscriber,
    pub(super) queue: VecDeque<Request>,
    pub(super) execution: Option<Execution>,
    pub(super) latest: Option<JointState>,
    advanced_at: Instant,
    /// A plan whose executor shows no progress for this long is aborted.
    stall_timeout: Duration,
    goal_tolerance: GoalTolerance,
    /// The arm's planning thread, and the job it has under way.
    pub(super) worker: Worker,
    pub(super) planning: Option<Planning>,
    /// `planner.held_part = "plan_from_hand"`: a part left in the hand is not put down
    /// first when the next task moves it on from where it is.
    plan_from_hand: bool,
}

impl Arm {
    /// The arm `arm` of `config`, with its clients of the executor's services.
    pub(super) fn new(
        config: &CellConfig,
        robot: &RobotModel,
        node: &Node<services::Ipc>,
        names: &ServiceNames,
        arm: &cell_config::ArmConfig,
    ) -> anyhow::Result<Self> {
        let link = config
            .bridge
            .remote_arms
            .contains(&arm.name)
            .then(|| RemoteLink::new(config, node, names, &arm.name))
            .transpose()?;
        let planner = RequestPlanner::new(config, robot.clone(), arm)
            .with_timeout(Duration::from_secs_f64(config.planner.plan_timeout_s));
        let settings = worker::Settings {
            name: arm.name.clone(),
            alternatives: config.planner.alternatives as usize,
            stall_timeout: Duration::from_secs_f64(config.planner.stall_timeout_s),
            executor_tick: Duration::from_secs_f64(1.0 / config.executor.rate_hz),
            block: BlockMoves::from_env().map_err(anyhow::Error::msg)?,
        };
        Ok(Arm {
            name: arm.name.clone(),
            link,
            worker: Worker::start(planner, settings, names)?,
            planning: None,
            trajectory: services::trajectory_client(node, names, &arm.name)?,
            commands: services::command_client(node, names, &arm.name)?,
            reset_sent: None,
            faulted_since: None,
            part_moving_since: None,
            recovery_tried: false,
            state: services::state_subscriber(node, names, &arm.name)?,
            queue: VecDeque::new(),
            execution: None,
            latest: None,
            advanced_at: Instant::now(),
            stall_timeout: Duration::from_secs_f64(config.planner.stall_timeout_s),
            goal_tolerance: GoalTolerance::of_cell(config),
            plan_from_hand: config.planner.held_part == "plan_from_hand",
        })
    }

    /// One loop turn of the arm.
    pub(super) fn service(&mut self, plans: &PlanServer, log: &mut PlanLog) -> anyhow::Result<()> {
        self.take_state()?;
        log.at_executor_time(self.latest.map(|s| s.time_s));
        self.drop_cancelled(plans, log);
        self.route_worker_news(plans, log)?;
        let Some(silent_after) = self.watch_link(plans, log)? else {
            // Requests wait for the link (up to the launcher's task timeout).
            return Ok(());
        };
        let alive = self.latest.is_some() && self.advanced_at.elapsed() < silent_after;
        if let Some(exe) = &self.execution {
            let now_pid = self.latest.map_or(0, |s| s.executor_pid);
            if now_pid != exe.executor_pid {
                // A restarted executor knows nothing of the plan: it ended with the old one.
                let text = format!(
                    "the executor was replaced (pid {} → {now_pid}) during the plan",
                    exe.executor_pid
                );
                self.abort(plans, log, FailureReason::ExecutorGone, &text);
                return Ok(());
            }
            if !alive {
                self.executor_silent(plans, log);
                return Ok(());
            }
            return self.stream(plans, log);
        }
        if !alive || self.planning.is_some() {
            // (A plan under way waits for its worker.)
            return Ok(());
        }
        let mode = self.latest.map_or(ExecutorMode::Fault, |s| {
            ExecutorMode::try_from(s.mode).unwrap_or(ExecutorMode::Fault)
        });
        if self.put_down_held_part(mode) || self.queue.is_empty() {
            return Ok(());
        }
        if mode != ExecutorMode::Fault {
            self.faulted_since = None;
        }
        self.start_next(plans, mode, log);
        Ok(())
    }

    /// Takes the executor's newest state. A dead executor's last sample can linger beside
    /// its successor's until its resources are cleaned; only a live process's state
    /// counts. (The process check reads /proc: only when the sample's process changes.) A
    /// remote executor's process is on its own host: its bridge vouches for it.
    fn take_state(&mut self) -> anyhow::Result<()> {
        let Some(sample) = self.state.latest()? else {
            return Ok(());
        };
        let state = *sample.payload();
        let live = self.link.is_some()
            || self
                .latest
                .is_some_and(|s| s.executor_pid == state.executor_pid)
            || process_alive(state.executor_pid);
        if state.validate().is_ok() && live {
            let same = |s: &JointState| s.executor_pid == state.executor_pid;
            if self.latest.is_none_or(|s| !same(&s) || s.tick < state.tick) {
                self.advanced_at = Instant::now();
            }
            self.latest = Some(state);
        }
        Ok(())
    }

    /// For a remote arm, what its link says: a loss (now, or meanwhile) ends the running
    /// plan with the arm stopped. How long the executor may be silent; `None` while the
    /// link is down.
    fn watch_link(
        &mut self,
        plans: &PlanServer,
        log: &mut PlanLog,
    ) -> anyhow::Result<Option<Duration>> {
        let Some(link) = &mut self.link else {
            return Ok(Some(EXECUTOR_TIMEOUT));
        };
        let lost_meanwhile = link.poll()?;
        let silent_after = EXECUTOR_TIMEOUT.max(link.timeout);
        let down = link.lost();
        let why = down.clone().or_else(|| {
            lost_meanwhile.then(|| "the link to its host was lost and is back".to_string())
        });
        if let Some(why) = why
            && self.execution.is_some()
        {
            let text = format!(
                "arm `{}`: {why}; the arm stops on its path and holds",
                self.name
            );
            // Also for a loss only this side saw (while down, refused at once).
            self.stop_executor();
            self.abort(plans, log, FailureReason::LinkLost, &text);
        }
        Ok(down.is_none().then_some(silent_after))
    }

    /// A part left in the hand (a task aborted while it held it) is put down before
    /// anything else: once each time the hand is found holding it with no plan. (When
    /// that finds no placement, a task without `from` still starts from the grip.) With
    /// `planner.held_part = "plan_from_hand"`, a next task that moves that part on from
    /// where it is starts from the grip instead. True when a put-down was started.
    fn put_down_held_part(&mut self, mode: ExecutorMode) -> bool {
        let held = self
            .latest
            .is_some_and(|s| s.part_status == PartStatus::Held.code());
        let next_moves_it = self.queue.front().is_some_and(|r| {
            let r = r.payload();
            r.starts_from_world()
                && self.latest.as_ref().and_then(world::scene_part)
                    == Some((r.object.to_display(), r.object_scale))
        });
        if !held {
            self.recovery_tried = false;
            return false;
        }
        if mode != ExecutorMode::Idle
            || self.recovery_tried
            || (self.plan_from_hand && next_moves_it)
        {
            return false;
        }
        self.recovery_tried = true;
        if let Some(state) = self.latest {
            self.submit(Job::Recover {
                state: Box::new(state),
            });
        }
        true
    }

    /// With no plan running and requests waiting, what the executor's mode allows: an
    /// idle arm starts the next; one holding after a plan of ours ended is reset; a fault
    /// waits for an operator's reset, then fails what waits.
    fn start_next(&mut self, plans: &PlanServer, mode: ExecutorMode, log: &mut PlanLog) {
        match mode {
            ExecutorMode::Idle => {
                // A task from the world state waits for its part to settle (up to the
                // stall timeout; then it is refused with the reason).
                let settling = self
                    .queue
                    .front()
                    .is_some_and(|r| r.payload().starts_from_world())
                    && self
                        .latest
                        .is_some_and(|s| s.part_status == PartStatus::Moving.code());
                let since = *self.part_moving_since.get_or_insert_with(Instant::now);
                if settling && since.elapsed() < self.stall_timeout {
                    return;
                }
                self.part_moving_since = None;
                if let Some(request) = self.queue.pop_front() {
                    self.start(plans, request, log);
                }
            }
            // Holding with no plan of ours running: a plan ended (underrun, or a stop the
            // cell sent). Nothing of it is left to execute, so reset and go on. An
            // operator's stop or hold stands: the queue waits for the operator.
            ExecutorMode::Holding
                if self.latest.is_some_and(|s| s.operator_hold == 0)
                    && self
                        .reset_sent
                        .is_none_or(|t| t.elapsed() > Duration::from_secs(1)) =>
            {
                self.reset_sent = Some(Instant::now());
                let _ = self.commands.send(&cell_ipc::ExecutorCommand::from_cell(
                    0,
                    cell_ipc::CommandKind::Reset,
                ));
            }
            // A fault needs a reset, by an operator or a supervisor that brought the robot
            // back: what waits waits for it up to the stall timeout, then fails (the
            // planner never resets a fault itself).
            ExecutorMode::Fault => {
                let since = *self.faulted_since.get_or_insert_with(Instant::now);
                if since.elapsed() >= self.stall_timeout {
                    self.fail_queue_of_faulted_arm(plans, log);
                }
            }
            _ => {}
        }
    }

    fn fail_queue_of_faulted_arm(&mut self, plans: &PlanServer, log: &mut PlanLog) {
        let reason = self.latest.map_or(FailureReason::Internal, |s| {
            FailureReason::try_from(s.last_abort).unwrap_or(FailureReason::Internal)
        });
        let text = events::faulted_text(&self.name, reason, self.stall_timeout);
        while let Some(request) = self.queue.pop_front() {
            let ends = (PlanEventKind::Failed, FailureReason::ExecutorRejected);
            end_with_failure(plans, log, Some(&self.name), &request, ends, &text);
        }
    }

    /// The state stopped during a plan. A dead executor ends the plan at once; a live
    /// one that is frozen (SIGSTOP, a debugger) or starved gets the stall timeout.
    fn executor_silent(&mut self, plans: &PlanServer, log: &mut PlanLog) {
        let pid = self.latest.map_or(0, |s| s.executor_pid);
        if self.link.is_none() && !process_alive(pid) {
            let text = format!("the executor (pid {pid}) is gone: its state stopped");
            self.abort(plans, log, FailureReason::ExecutorGone, &text);
        } else if self.advanced_at.elapsed() > self.stall_timeout {
            let text = format!(
                "the executor (pid {pid}) is alive but has published nothing for {:.1} s; stopped it",
                self.advanced_at.elapsed().as_secs_f64()
            );
            self.stop_executor();
            self.abort(plans, log, FailureReason::ExecutorStalled, &text);
        }
    }

    /// Advances the running plan a loop turn ([`stream::advance`]) and does what it found.
    pub(super) fn stream(&mut self, plans: &PlanServer, log: &mut PlanLog) -> anyhow::Result<()> {
        let Some(state) = self.latest else {
            return Ok(());
        };
        let Some(exe) = self.execution.as_mut() else {
            return Ok(());
        };
        let streaming = Streaming {
            trajectory: &self.trajectory,
            tolerance: self.goal_tolerance,
            stall_timeout: self.stall_timeout,
        };
        match stream::advance(exe, &state, &streaming)? {
            Step::Going(Some(progress)) => {
                if let Some(request) = &exe.request {
                    let r = exe.payload;
                    let executing = PlanEvent {
                        progress,
                        ..event(&r, PlanEventKind::Executing)
                    };
                    let _ = plans.respond(request, &executing);
                }
            }
            Step::Going(None) => {}
            Step::Completed => self.complete(plans, &state, log),
            Step::Stale(text) => self.plan_again(&text, log),
            Step::Ends { reason, text, then } => match then {
                Then::Nothing => self.abort(plans, log, reason, &text),
                Then::Stop => {
                    self.stop_executor();
                    self.abort(plans, log, reason, &text);
                }
                Then::RestOnPath(why) => {
                    let rest = self.rest_on_path(&why, log);
                    self.abort(plans, log, reason, &text);
                    self.install_rest(rest, plans, log);
                }
            },
        }
        Ok(())
    }

    /// The executor completed the running plan: a client's ends done or failed by its
    /// goal check; the cell's own is noted.
    fn complete(&mut self, plans: &PlanServer, state: &JointState, log: &mut PlanLog) {
        let Some(exe) = self.execution.take() else {
            return;
        };
        let r = exe.payload;
        let Some(request) = &exe.request else {
            // The cell's own plan: a held part put down, or a plan brought to rest.
            let text = events::own_plan_done_text(exe.rest_of, state);
            recovery_note(&self.name, log, &text, Level::Info);
            return;
        };
        let end = goal::completion(&r, exe.part_goal, state.part_pose, self.goal_tolerance);
        let _ = plans.respond(request, &end);
        let (text, level) = match end.kind == PlanEventKind::Done.code() {
            true => (format!("request {} done", r.request_id), Level::Info),
            false => (end.text.to_display().to_string(), Level::Warn),
        };
        log.event(Some(&self.name), &text, level);
    }

    /// The running plan's end on its own path ([`rest::replacement`]), `why` it ends: a
    /// plan of the cell's own that replaces it from a little ahead of the arm and slows
    /// along it to rest (the executor completes it and stands idle), for the caller to
    /// install once the running plan is done with; or, where none fits, a stop sent now.
    pub(super) fn rest_on_path(&self, why: &str, log: &mut PlanLog) -> Option<Execution> {
        let exe = self.execution.as_ref()?;
        match rest::replacement(exe, self.latest, &self.worker.cell, &self.name) {
            Ok((own, gives_way)) => {
                recovery_note(&self.name, log, &format!("{why}: {gives_way}"), Level::Warn);
                Some(own)
            }
            Err(e) => {
                self.stop_executor();
                let text = format!("{why}: the arm stops on its path ({e})");
                recovery_note(&self.name, log, &text, Level::Warn);
                None
            }
        }
    }

    /// Makes `rest` ([`Self::rest_on_path`]) the arm's execution and sends it.
    pub(super) fn install_rest(
        &mut self,
        rest: Option<Execution>,
        plans: &PlanServer,
        log: &mut PlanLog,
    ) {
        if let Some(rest) = rest {
            self.send(rest, plans, log);
        }
    }

    /// Makes `exe` the arm's execution and sends its first segments at once.
    pub(super) fn send(&mut self, exe: Execution, plans: &PlanServer, log: &mut PlanLog) {
        self.execution = Some(exe);
        if let Err(e) = self.stream(plans, log) {
            eprintln!("planner: warning: {e:#}");
        }
    }

    /// A request whose client let it go (`cell cancel`, or the client is gone) is
    /// cancelled: a queued one is dropped unplanned, a running one's arm stops on its path.
    fn drop_cancelled(&mut self, plans: &PlanServer, log: &mut PlanLog) {
        let name = &self.name;
        self.queue.retain(|request| {
            let keep = request.is_connected();
            if !keep {
                let id = request.payload().request_id;
                let text = format!("request {id} cancelled by its client before it started");
                log.event(Some(name), &text, Level::Warn);
            }
            keep
        });
        if let Some(planning) = self.planning.as_mut()
            && planning.request.as_ref().is_some_and(|r| !r.is_connected())
        {
            // Its worker's news is dropped: nothing of it reaches the executor.
            planning.request = None;
            let id = planning.payload.request_id;
            let text = format!("request {id} cancelled by its client while it was planned");
            log.event(Some(name), &text, Level::Warn);
        }
        if let Some(exe) = self.execution.as_ref()
            && exe.request.as_ref().is_some_and(|r| !r.is_connected())
        {
            let id = exe.payload.request_id;
            let rest = self.rest_on_path(&format!("request {id} cancelled by its client"), log);
            self.execution = None;
            self.install_rest(rest, plans, log);
        }
    }

    /// Nothing of an abandoned plan may run later: a stop drops what the executor queued.
    fn stop_executor(&self) {
        let stop = cell_ipc::ExecutorCommand::from_cell(0, cell_ipc::CommandKind::Stop);
        let _ = self.commands.send(&stop);
    }

    /// Ends the running plan with `reason` and `text`: its client hears it aborted; a
    /// recovery's end is noted; a rest on the path that did not take stops the arm.
    pub(super) fn abort(
        &mut self,
        plans: &PlanServer,
        log: &mut PlanLog,
        reason: FailureReason,
        text: &str,
    ) {
        let Some(exe) = self.execution.take() else {
            return;
        };
        if let Some(id) = exe.rest_of {
            // The replacement did not take: the old plan may still run; stop it.
            self.stop_executor();
            let text = format!(
                "request {id}'s slow-down on its path ended ({}): {text}; the arm stops on its path",
                reason.name()
            );
            recovery_note(&self.name, log, &text, Level::Warn);
            return;
        }
        match &exe.request {
            Some(request) => {
                let ends = (PlanEventKind::Aborted, reason);
                end_with_failure(plans, log, Some(&self.name), request, ends, text);
            }
            None => {
                let text = format!(
                    "recovery aborted ({}): {text}; the part stays where it is",
                    reason.name()
                );
                recovery_note(&self.name, log, &text, Level::Error);
            }
        }
    }
}
