//! One arm as the planner serves it: its queue of requests, the plan it is streaming to
//! the arm's executor, and what the executor's state says of it.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use anyhow::Context;
use cell_config::CellConfig;
use cell_ipc::services::{self, Pending, RequestClient, StateSubscriber};
use cell_ipc::{
    AckStatus, ExecutorMode, FailureReason, FixedText, JointState, PartStatus, PlanEvent,
    PlanEventKind, RejectReason, SegmentAck, ServiceNames, TrajectorySegment,
};
use cell_robot::RobotModel;
use iceoryx2::node::Node;

use cell_ipc::{RECOVERY_PLAN_IDS, REST_PLAN_IDS};

use super::watch::{Progress, RemoteLink, process_alive, reused_plan_id};
use super::worker::{self, Job, Outcome, Worker};
use super::world;
use super::{
    EXECUTOR_TIMEOUT, LOOKAHEAD_SEGMENTS, PROGRESS_PERIOD, PlanServer, Request, end_with_failure,
    event, failed, goal, rest, segments,
};
use crate::plan::{BlockMoves, PlanFailure, PlanRequest, RequestPlanner};
use crate::viz::{Level, PlanLog, PlanView};

struct Execution {
    /// The client's request; `None` for the cell's own plans (a held part put down, or a
    /// plan brought to rest on its path).
    request: Option<Request>,
    /// For a plan that brings another to rest on its path ([`rest::rest_on_path`]): the
    /// request whose plan it replaces.
    rest_of: Option<u64>,
    /// What the request asked (for a recovery, its plan id, arm and part).
    payload: cell_ipc::PlacementRequest,
    part_goal: cell_ipc::Pose,
    /// Where each intermediate placement should have left the part, checked when the
    /// segment that comes back for it starts, in plan order.
    rest_checks: VecDeque<RestCheck>,
    plan_id: u64,
    segments: Vec<Box<TrajectorySegment>>,
    /// More segments may follow (a streamed plan still planned): each sent segment says
    /// there is at least one more.
    open: bool,
    durations: Vec<f64>,
    sent: usize,
    pending: Vec<Pending<TrajectorySegment, SegmentAck>>,
    last_progress: Instant,
    /// The executor process the plan was sent to.
    executor_pid: u32,
    /// What the executor's state last showed of the plan, and since when.
    progress: Progress,
    progress_at: Instant,
    /// A segment the executor refused because it was stopped or faulted, and since when:
    /// its own abort (with the stop's or the fault's reason) ends the plan, or, if none
    /// comes within [`REFUSED_GRACE`], the refusal does.
    refused: Option<(Instant, String)>,
}

/// How long a plan whose segment a stopped or faulted executor refused waits for the
/// executor's own abort before it ends `executor_rejected`.
const REFUSED_GRACE: Duration = Duration::from_secs(2);

/// An intermediate placement the plan expects the part to rest on.
struct RestCheck {
    /// The segment that begins the approach to pick it up again.
    segment: usize,
    /// Which transfer picks it up (1 = after the first regrasp).
    transfer: usize,
    pose: cell_ipc::Pose,
}

/// A job the arm's worker has under way.
struct Planning {
    job: u64,
    /// The client's request until its plan starts or fails; `None` for a recovery.
    request: Option<Request>,
    payload: cell_ipc::PlacementRequest,
    began: Instant,
    /// A streamed plan's request, its moves' first segments, and when its first move
    /// went out.
    plan_request: Option<PlanRequest>,
    firsts: Vec<usize>,
    first_move_s: f64,
}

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
    execution: Option<Execution>,
    pub(super) latest: Option<JointState>,
    advanced_at: Instant,
    /// A plan whose executor shows no progress for this long is aborted.
    stall_timeout: Duration,
    goal_tolerance: goal::GoalTolerance,
    /// The arm's planning thread, and the job it has under way.
    worker: Worker,
    planning: Option<Planning>,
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
            goal_tolerance: goal::GoalTolerance::of_cell(config),
            plan_from_hand: config.planner.held_part == "plan_from_hand",
        })
    }

    pub(super) fn service(&mut self, plans: &PlanServer, log: &mut PlanLog) -> anyhow::Result<()> {
        if let Some(sample) = self.state.latest()? {
            let state = *sample.payload();
            // A dead executor's last sample can linger beside its successor's until its
            // resources are cleaned; only a live process's state counts.
            // (The process check reads /proc: only when the sample's process changes.) A
            // remote executor's process is on its own host: its bridge vouches for it.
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
        }
        log.at_executor_time(self.latest.map(|s| s.time_s));
        self.drop_cancelled(plans, log);
        self.route_worker_news(plans, log)?;
        let mut silent_after = EXECUTOR_TIMEOUT;
        if let Some(link) = &mut self.link {
            let lost_meanwhile = link.poll()?;
            silent_after = silent_after.max(link.timeout);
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
            if down.is_some() {
                // Requests wait for the link (up to the launcher's task timeout).
                return Ok(());
            }
        }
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
                return self.executor_silent(plans, log);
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
        // A part left in the hand (a task aborted while it held it) is put down before
        // anything else: once each time the hand is found holding it with no plan. (When
        // that finds no placement, a task without `from` still starts from the grip.)
        let held = self
            .latest
            .is_some_and(|s| s.part_status == PartStatus::Held.code());
        // With `planner.held_part = "plan_from_hand"`, a next task that moves that part on
        // from where it is starts from the grip instead.
        let next_moves_it = self.queue.front().is_some_and(|r| {
            let r = r.payload();
            r.starts_from_world()
                && self.latest.as_ref().and_then(world::scene_part)
                    == Some((r.object.to_display(), r.object_scale))
        });
        if !held {
            self.recovery_tried = false;
        } else if mode == ExecutorMode::Idle
            && !self.recovery_tried
            && !(self.plan_from_hand && next_moves_it)
        {
            self.recovery_tried = true;
            self.recover();
            return Ok(());
        }
        if self.queue.is_empty() {
            return Ok(());
        }
        if mode != ExecutorMode::Fault {
            self.faulted_since = None;
        }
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
                    return Ok(());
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
                if since.elapsed() < self.stall_timeout {
                    return Ok(());
                }
                let reason = self.latest.map_or(FailureReason::Internal, |s| {
                    FailureReason::try_from(s.last_abort).unwrap_or(FailureReason::Internal)
                });
                let text = format!(
                    "arm `{}` is faulted ({}) and was not reset within {:.0} s; reset it before sending tasks",
                    self.name,
                    reason.name(),
                    self.stall_timeout.as_secs_f64()
                );
                while let Some(request) = self.queue.pop_front() {
                    end_with_failure(
                        plans,
                        log,
                        Some(&self.name),
                        &request,
                        (PlanEventKind::Failed, FailureReason::ExecutorRejected),
                        &text,
                    );
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// The state stopped during a plan. A dead executor ends the plan at once; a live
    /// one that is frozen (SIGSTOP, a debugger) or starved gets the stall timeout.
    fn executor_silent(&mut self, plans: &PlanServer, log: &mut PlanLog) -> anyhow::Result<()> {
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
        Ok(())
    }

    /// Hands `request` to the arm's worker, unless its id is refused.
    fn start(&mut self, plans: &PlanServer, request: Request, log: &mut PlanLog) {
        let r = *request.payload();
        let own = (r.request_id & RECOVERY_PLAN_IDS != 0).then(|| {
            format!(
                "request id {} is in the range the cell keeps for its own plans (2^62 and up); use a smaller one",
                r.request_id
            )
        });
        // (Where a request without `from` starts, the worker finds out.)
        let refused = own.or_else(|| reused_plan_id(self.latest, r.request_id, &self.name));
        if let Some(text) = refused {
            end_with_failure(
                plans,
                log,
                Some(&self.name),
                &request,
                (PlanEventKind::Failed, FailureReason::InvalidRequest),
                &text,
            );
            return;
        }
        self.submit(Job::Plan {
            request: Box::new(r),
            state: self.latest.map(Box::new),
        });
        if let Some(planning) = self.planning.as_mut() {
            planning.request = Some(request);
        }
    }

    /// Hands `job` to the arm's worker (a failure to, which only a worker that panicked
    /// gives, is printed: the request then waits for nothing and ends by its timeout).
    fn submit(&mut self, job: Job) {
        let payload = match &job {
            Job::Plan { request, .. } => **request,
            Job::Recover { state } => cell_ipc::PlacementRequest {
                // The cell's own plan ids: above any client's, one per executor tick.
                request_id: RECOVERY_PLAN_IDS | state.tick,
                arm: FixedText::truncated(&self.name),
                object: state.part_object,
                object_scale: state.part_scale,
                ..cell_ipc::PlacementRequest::default()
            },
        };
        // Before the worker has it: its first move's time is from here.
        let began = Instant::now();
        match self.worker.submit(job) {
            Ok(job) => {
                self.planning = Some(Planning {
                    job,
                    request: None,
                    payload,
                    began,
                    plan_request: None,
                    firsts: Vec::new(),
                    first_move_s: 0.0,
                });
            }
            Err(e) => eprintln!("planner: {}: {e:#}", self.name),
        }
    }

    /// Routes what the worker found of the job under way; a former job's news is
    /// dropped (its request was cancelled or its plan ended meanwhile).
    fn route_worker_news(&mut self, plans: &PlanServer, log: &mut PlanLog) -> anyhow::Result<()> {
        while let Some((job, outcome)) = self.worker.next()? {
            let Some(planning) = self.planning.as_mut().filter(|p| p.job == job) else {
                continue;
            };
            let r = planning.payload;
            // The plan streaming to the executor, if it is this job's.
            let streaming = self
                .execution
                .as_ref()
                .is_some_and(|e| e.plan_id == r.request_id && e.open);
            match outcome {
                Outcome::Over => self.planning = None,
                Outcome::Refused(reason, text) => {
                    if let Some(request) = planning.request.take() {
                        let ends = (PlanEventKind::Failed, reason);
                        end_with_failure(plans, log, Some(&self.name), &request, ends, &text);
                    }
                }
                Outcome::Unplanned {
                    plan_request,
                    report,
                    part_start,
                } => {
                    if let Some(request) = planning.request.take() {
                        self.unplanned(plans, &request, &plan_request, &report, part_start, log);
                    }
                }
                Outcome::Whole {
                    plan_request,
                    report,
                    runners_up,
                    plan_time_s,
                    part_start,
                } => {
                    if let Some(request) = planning.request.take() {
                        let planned = (&plan_request, &report, runners_up.as_slice());
                        self.execute_whole(plans, request, planned, plan_time_s, part_start, log);
                    }
                }
                Outcome::First {
                    plan_request,
                    moves,
                    part_start,
                } => {
                    if let Some(request) = planning.request.take() {
                        planning.plan_request = Some(plan_request);
                        self.execute_first(plans, request, &moves, part_start, log);
                    }
                }
                Outcome::More(moves) => {
                    if let Some(exe) = self.execution.as_mut().filter(|_| streaming) {
                        let firsts = &mut planning.firsts;
                        segments::append_segments(&mut exe.segments, firsts, r.request_id, &moves);
                    }
                }
                Outcome::Repaired(text) => recovery_note(&self.name, log, &text, Level::Warn),
                Outcome::Finished {
                    report,
                    plan_time_s,
                    repairs,
                } => {
                    if streaming {
                        self.streamed(plans, &report, plan_time_s, repairs, log);
                    }
                }
                Outcome::Ended(reason, text) => {
                    if streaming {
                        let id = r.request_id;
                        let rest = self.rest_on_path(&format!("request {id} cannot go on"), log);
                        self.abort(plans, log, reason, &text);
                        self.install_rest(rest, plans, log);
                    }
                }
                Outcome::Recovery(found) => self.put_down(plans, found, log),
            }
        }
        Ok(())
    }

    /// Executes `request`'s plan, found whole: every segment is known before the first
    /// goes out.
    fn execute_whole(
        &mut self,
        plans: &PlanServer,
        request: Request,
        (plan_request, report, runners_up): (&PlanRequest, &crate::plan::PlanReport, &[f64]),
        plan_time_s: f64,
        part_start: nalgebra::Isometry3<f64>,
        log: &mut PlanLog,
    ) {
        let r = *request.payload();
        let (Ok(plan), Some(Ok(motion))) = (&report.plan, &report.motion) else {
            return;
        };
        let part = segments::PartAt {
            object: r.object,
            scale: r.object_scale,
            pose: part_start,
        };
        // A request from the world state moves the part where the scene has it.
        let new_part = (!r.starts_from_world()).then_some(&part);
        let (segments, firsts) = segments::to_segments(r.request_id, motion, new_part);
        let planned = PlanEvent {
            plan_time_s,
            ..planned_event(&r, report, runners_up, segments.len(), "")
        };
        let mut exe = self.execution_of(Some(request), r, segments);
        exe.part_goal = planned.part_goal;
        exe.rest_checks = rest_checks(&motion.moves, &firsts, plan);
        if let Some(request) = &exe.request {
            let _ = plans.respond(request, &planned);
        }
        self.execution = Some(exe);
        // The first segments go out before the plan is drawn, so logging adds nothing to
        // the time to first motion.
        if let Err(e) = self.stream(plans, log) {
            eprintln!("planner: warning: {e:#}");
        }
        log.plan(&PlanView {
            runner_up_s: runners_up,
            ..self.view(r.request_id, plan_request, report, Some(part_start))
        });
    }

    /// Starts `request`'s streamed plan with its first move (`moves`): it goes to the
    /// executor now, and the rest follows as the worker plans it (see
    /// [`crate::plan::MotionStream`]).
    fn execute_first(
        &mut self,
        plans: &PlanServer,
        request: Request,
        moves: &[crate::motion::Move],
        part_start: nalgebra::Isometry3<f64>,
        log: &mut PlanLog,
    ) {
        let r = *request.payload();
        let Some(planning) = self.planning.as_mut() else {
            return;
        };
        let mut segments = Vec::new();
        segments::append_segments(&mut segments, &mut planning.firsts, r.request_id, moves);
        // A request from the world state moves the part where the scene has it.
        if !r.starts_from_world() {
            let part = segments::PartAt {
                object: r.object,
                scale: r.object_scale,
                pose: part_start,
            };
            segments::set_part(&mut segments, &part);
        }
        let mut exe = self.execution_of(Some(request), r, segments);
        exe.open = true;
        self.execution = Some(exe);
        if let Err(e) = self.stream(plans, log) {
            eprintln!("planner: warning: {e:#}");
        }
        if let Some(planning) = self.planning.as_mut() {
            planning.first_move_s = planning.began.elapsed().as_secs_f64();
        }
    }

    /// The streamed plan is complete (`report`): its last segments may say so, and the
    /// client hears it was planned.
    fn streamed(
        &mut self,
        plans: &PlanServer,
        report: &crate::plan::PlanReport,
        plan_time_s: f64,
        repairs: usize,
        log: &mut PlanLog,
    ) {
        let (Some(planning), Some(exe)) = (self.planning.as_ref(), self.execution.as_mut()) else {
            return;
        };
        let (Ok(plan), Some(Ok(motion))) = (&report.plan, &report.motion) else {
            return;
        };
        let r = planning.payload;
        let first_ms = planning.first_move_s * 1e3;
        let note = match repairs {
            0 => format!("; first move out after {first_ms:.2} ms"),
            n => format!("; first move out after {first_ms:.2} ms, repaired in flight {n}×"),
        };
        let planned = PlanEvent {
            plan_time_s,
            ..planned_event(&r, report, &[], exe.segments.len(), &note)
        };
        exe.open = false;
        exe.durations = segments::durations(&exe.segments);
        exe.part_goal = planned.part_goal;
        exe.rest_checks = rest_checks(&motion.moves, &planning.firsts, plan);
        if let Some(request) = &exe.request {
            let _ = plans.respond(request, &planned);
        }
        let plan_request = planning
            .plan_request
            .unwrap_or_else(|| segments::plan_request(&r));
        let part_start = plan.path.first().map(|n| n.world);
        log.plan(&self.view(r.request_id, &plan_request, report, part_start));
    }

    /// Ends `request`, whose plan or motion `report` did not find, with why.
    fn unplanned(
        &self,
        plans: &PlanServer,
        request: &Request,
        plan_request: &PlanRequest,
        report: &crate::plan::PlanReport,
        part_start: Option<nalgebra::Isometry3<f64>>,
        log: &mut PlanLog,
    ) {
        let r = *request.payload();
        let text = report.reason().unwrap_or_default();
        let reason = plan_failure_reason(&report.plan);
        let _ = plans.respond(request, &failed(&r, PlanEventKind::Failed, reason, &text));
        log.plan(&self.view(r.request_id, plan_request, report, part_start));
    }

    /// A plan of `segments` for `payload`, about to be sent to the executor as it is now.
    fn execution_of(
        &self,
        request: Option<Request>,
        payload: cell_ipc::PlacementRequest,
        segments: Vec<Box<TrajectorySegment>>,
    ) -> Execution {
        let state = self.latest.unwrap_or_default();
        Execution {
            request,
            payload,
            part_goal: cell_ipc::Pose::default(),
            rest_checks: VecDeque::new(),
            plan_id: payload.request_id,
            durations: segments::durations(&segments),
            segments,
            open: false,
            sent: 0,
            pending: Vec::new(),
            last_progress: Instant::now(),
            executor_pid: state.executor_pid,
            progress: Progress::of(&state),
            progress_at: Instant::now(),
            refused: None,
            rest_of: None,
        }
    }

    /// The running plan's end on its own path ([`rest::rest_on_path`]), `why` it ends: a
    /// plan of the cell's own that replaces it from a little ahead of the arm and slows
    /// along it to rest (the executor completes it and stands idle), for the caller to
    /// install once the running plan is done with; or, where none fits, a stop sent now.
    fn rest_on_path(&self, why: &str, log: &mut PlanLog) -> Option<Execution> {
        let exe = self.execution.as_ref()?;
        let rest = self
            .latest
            .ok_or_else(|| "no state".to_string())
            .and_then(|state| {
                let id = RECOVERY_PLAN_IDS | REST_PLAN_IDS | state.tick;
                let streamed = exe.sent.saturating_sub(exe.pending.len());
                let cell = &self.worker.cell;
                let limits = crate::motion::timing::TimingLimits {
                    speed_rad_s: cell.robot.velocity_limits(),
                    accel_rad_s2: cell.params.acceleration_limits_rad_s2,
                    min_interval_s: cell.params.min_waypoint_interval_s,
                };
                let rest = rest::rest_on_path(&exe.segments, streamed, &state, &limits, id)?;
                Ok((state, id, rest))
            });
        let (state, id, rest) = match rest {
            Ok(found) => found,
            Err(e) => {
                self.stop_executor();
                let text = format!("{why}: the arm stops on its path ({e})");
                recovery_note(&self.name, log, &text, Level::Warn);
                return None;
            }
        };
        let text = format!(
            "{why}: its plan gives way {:.2} s into its motion to a slow-down along its path, standing {:.0} ms later",
            rest.at_s,
            rest.stops_in_s * 1e3
        );
        recovery_note(&self.name, log, &text, Level::Warn);
        let payload = cell_ipc::PlacementRequest {
            request_id: id,
            arm: FixedText::truncated(&self.name),
            object: state.part_object,
            object_scale: state.part_scale,
            ..cell_ipc::PlacementRequest::default()
        };
        let mut own = self.execution_of(None, payload, vec![rest.segment]);
        own.rest_of = Some(exe.payload.request_id);
        Some(own)
    }

    /// Makes `rest` ([`Self::rest_on_path`]) the arm's execution and sends it.
    fn install_rest(&mut self, rest: Option<Execution>, plans: &PlanServer, log: &mut PlanLog) {
        if let Some(rest) = rest {
            self.execution = Some(rest);
            if let Err(e) = self.stream(plans, log) {
                eprintln!("planner: warning: {e:#}");
            }
        }
    }

    /// Puts down the part an aborted task left in the hand: into the nearest planar
    /// placement the grip reaches, then home (the cell's own plan, no client's). When no
    /// spot is found the part stays held and says so; a task without `from` is then
    /// refused until an operator takes the part. The worker looks for the spot.
    fn recover(&mut self) {
        if let Some(state) = self.latest {
            self.submit(Job::Recover {
                state: Box::new(state),
            });
        }
    }

    /// Executes the put-down the worker `found` for the recovery under way.
    fn put_down(
        &mut self,
        plans: &PlanServer,
        found: Result<(crate::motion::PutDown, f64), String>,
        log: &mut PlanLog,
    ) {
        let Some(planning) = self.planning.as_ref() else {
            return;
        };
        let payload = planning.payload;
        let (down, plan_ms) = match found {
            Ok(found) => found,
            Err(text) => return recovery_note(&self.name, log, &text, Level::Error),
        };
        let (segments, _) = segments::to_segments(payload.request_id, &down.motion, None);
        let at = down.part_world.translation.vector;
        let text = format!(
            "recovery: putting the held `{}` down in {} placement {} at [{:.3}, {:.3}, {:.3}] m ({plan_ms:.1} ms to plan, {:.1} s of motion)",
            payload.object.to_display(),
            down.kind.name(),
            down.placement,
            at.x,
            at.y,
            at.z,
            down.motion.duration_s()
        );
        recovery_note(&self.name, log, &text, Level::Warn);
        let mut exe = self.execution_of(None, payload, segments);
        exe.part_goal = cell_ipc::Pose::from_isometry(&down.part_world);
        self.execution = Some(exe);
        if let Err(e) = self.stream(plans, log) {
            eprintln!("planner: warning: {e:#}");
        }
    }

    /// What the log draws of a finished plan.
    fn view<'a>(
        &'a self,
        request_id: u64,
        request: &'a PlanRequest,
        report: &'a crate::plan::PlanReport,
        part_start: Option<nalgebra::Isometry3<f64>>,
    ) -> PlanView<'a> {
        PlanView {
            arm: &self.name,
            request_id,
            executor_time_s: self.latest.map(|s| s.time_s),
            request,
            report,
            cell: &self.worker.cell,
            part_start,
            runner_up_s: &[],
        }
    }

    fn stream(&mut self, plans: &PlanServer, log: &mut PlanLog) -> anyhow::Result<()> {
        let Some(state) = self.latest else {
            return Ok(());
        };
        let Some(exe) = self.execution.as_mut() else {
            return Ok(());
        };
        let r = exe.payload;
        // Acks: a rejection ends the plan.
        let mut rejected = None;
        let mut refused = None;
        exe.pending.retain(|pending| match pending.receive() {
            Ok(Some(ack)) => {
                let ack = *ack.payload();
                let text = || {
                    format!(
                        "segment {} rejected: {}",
                        ack.segment_index,
                        ack.text.to_display()
                    )
                };
                match ack.validate() {
                    Ok((AckStatus::Accepted, _)) => {}
                    // The bridge answered: the segment never reached the executor.
                    Ok((_, RejectReason::LinkLost)) => {
                        rejected = Some((FailureReason::LinkLost, text()));
                    }
                    // Stopped or faulted: the executor ends the plan with its reason.
                    Ok((_, RejectReason::NotReady)) => refused = Some(text()),
                    _ => rejected = Some((FailureReason::ExecutorRejected, text())),
                }
                false
            }
            _ => true,
        });
        if let Some(text) = refused {
            exe.refused.get_or_insert((Instant::now(), text));
        }
        if let Some((reason, text)) = rejected {
            if reason == FailureReason::LinkLost {
                // Segments before it may have reached the arm: nothing of the plan may run.
                self.stop_executor();
            }
            self.abort(plans, log, reason, &text);
            return Ok(());
        }
        if state.last_completed_plan_id == exe.plan_id {
            let end = goal::completion(&r, exe.part_goal, state.part_pose, self.goal_tolerance);
            let Some(request) = &exe.request else {
                // The cell's own plan: a held part put down, or a plan brought to rest.
                let [x, y, z] = state.part_pose.translation_m;
                let part = PartStatus::try_from(state.part_status).map_or("unknown", |s| s.name());
                let text = match exe.rest_of {
                    Some(id) => format!(
                        "request {id}'s arm came to rest on its path; the part is at [{x:.3}, {y:.3}, {z:.3}] m ({part})"
                    ),
                    None => format!(
                        "recovery done: the part rests at [{x:.3}, {y:.3}, {z:.3}] m ({part})"
                    ),
                };
                recovery_note(&self.name, log, &text, Level::Info);
                self.execution = None;
                return Ok(());
            };
            let _ = plans.respond(request, &end);
            let (text, level) = match end.kind == PlanEventKind::Done.code() {
                true => (format!("request {} done", r.request_id), Level::Info),
                false => (end.text.to_display().to_string(), Level::Warn),
            };
            log.event(Some(&self.name), &text, level);
            self.execution = None;
            return Ok(());
        }
        let mode = ExecutorMode::try_from(state.mode).unwrap_or(ExecutorMode::Fault);
        let reason = FailureReason::try_from(state.last_abort).unwrap_or(FailureReason::Internal);
        if state.last_aborted_plan_id == exe.plan_id || mode == ExecutorMode::Fault {
            let at = state.part_pose.translation_m;
            let gripper = match reason {
                FailureReason::GripperFault => {
                    cell_gripper::robotiq::state_fault_text(state.gripper_fault)
                        .map_or_else(String::new, |t| format!(" ({t})"))
                }
                _ => String::new(),
            };
            let gripper = gripper + &joint_detail(reason, &state);
            let text = format!(
                "the executor ended the plan: {}{gripper} ({}); the part is at [{:.4}, {:.4}, {:.4}] m",
                reason.name(),
                mode.name(),
                at[0],
                at[1],
                at[2]
            );
            self.abort(plans, log, reason, &text);
            return Ok(());
        }
        if let Some((since, text)) = &exe.refused {
            if since.elapsed() > REFUSED_GRACE {
                let text = text.clone();
                self.abort(plans, log, FailureReason::ExecutorRejected, &text);
            }
            // No more segments for a plan the executor refuses.
            return Ok(());
        }
        if let Some(check) = exe.rest_checks.front()
            && state.active_plan_id == exe.plan_id
            && state.active_segment as usize >= check.segment
        {
            let (m, deg) = goal::pose_error(&check.pose, &state.part_pose);
            let (transfer, tolerance) = (check.transfer, self.goal_tolerance);
            exe.rest_checks.pop_front();
            if !tolerance.holds(m, deg) {
                let text = format!(
                    "regrasp {transfer}: the part rests {:.2} mm and {:.2}° from the placement the plan set it on (tolerance {:.2} mm, {:.2}°): it slid or toppled; stopped before going back for it",
                    m * 1e3,
                    deg,
                    tolerance.position_m * 1e3,
                    tolerance.angle_deg
                );
                let why = format!("request {}: a placed part is off its pose", r.request_id);
                let rest = self.rest_on_path(&why, log);
                self.abort(plans, log, FailureReason::PartOffGoal, &text);
                self.install_rest(rest, plans, log);
                return Ok(());
            }
        }
        let progress = Progress::of(&state);
        // An arm the operator holds (a hold, or speed 0) waits on purpose: not a stall.
        if progress != exe.progress || state.operator_hold == 1 {
            exe.progress = progress;
            exe.progress_at = Instant::now();
        } else if exe.progress_at.elapsed() > self.stall_timeout {
            let text = format!(
                "the executor made no progress on the plan for {:.1} s ({}); stopped it",
                self.stall_timeout.as_secs_f64(),
                mode.name()
            );
            self.stop_executor();
            self.abort(plans, log, FailureReason::ExecutorStalled, &text);
            return Ok(());
        }
        let executing = if state.active_plan_id == exe.plan_id {
            state.active_segment as usize
        } else {
            0
        };
        while exe.sent < exe.segments.len()
            && exe.sent < executing + LOOKAHEAD_SEGMENTS
            && exe.pending.len() < 2
        {
            let count = match exe.open {
                true => exe.sent + 2,
                false => exe.segments.len(),
            };
            exe.segments[exe.sent].segment_count = count as u32;
            let pending = self
                .trajectory
                .send(&exe.segments[exe.sent])
                .context("sending a segment")?;
            exe.pending.push(pending);
            exe.sent += 1;
        }
        if exe.last_progress.elapsed() >= PROGRESS_PERIOD {
            exe.last_progress = Instant::now();
            let total: f64 = exe.durations.iter().sum();
            let done: f64 = exe.durations[..executing.min(exe.durations.len())]
                .iter()
                .sum();
            let progress = if total > 0.0 {
                (done / total).clamp(0.0, 1.0)
            } else {
                0.0
            };
            if let Some(request) = &exe.request {
                let _ = plans.respond(
                    request,
                    &PlanEvent {
                        progress,
                        ..event(&r, PlanEventKind::Executing)
                    },
                );
            }
        }
        Ok(())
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
        let _ = self.commands.send(&cell_ipc::ExecutorCommand::from_cell(
            0,
            cell_ipc::CommandKind::Stop,
        ));
    }

    fn abort(&mut self, plans: &PlanServer, log: &mut PlanLog, reason: FailureReason, text: &str) {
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
            Some(request) => end_with_failure(
                plans,
                log,
                Some(&self.name),
                request,
                (PlanEventKind::Aborted, reason),
                text,
            ),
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

/// The wire's reason for a request whose plan `plan` is, or (`Ok`) whose motion failed.
pub(super) fn plan_failure_reason(
    plan: &Result<crate::graph::RegraspPlan, PlanFailure>,
) -> FailureReason {
    // The wire has no motion-failure code: blocked motion reads as a graph with no
    // feasible path left, which is what it amounts to after the retries.
    match plan {
        Err(PlanFailure::StartUnreachable | PlanFailure::NoPlaceFromHand { .. }) => {
            FailureReason::StartUnreachable
        }
        Err(PlanFailure::GoalUnreachable) => FailureReason::GoalUnreachable,
        Err(PlanFailure::NoCommonGrasp) => FailureReason::NoCommonGrasp,
        Err(PlanFailure::InvalidRequest(_)) => FailureReason::InvalidRequest,
        Err(PlanFailure::Timeout { .. }) => FailureReason::PlanTimeout,
        Err(PlanFailure::GraphDisconnected { .. }) | Ok(_) => FailureReason::GraphDisconnected,
    }
}

/// Each regrasp's placement, checked where the arm comes back for the part (the first
/// segment of its approach, `firsts` giving each move's first segment): a lean that slid
/// fails there, with its error, not at a grasp that closes on air.
fn rest_checks(
    moves: &[crate::motion::Move],
    firsts: &[usize],
    plan: &crate::graph::RegraspPlan,
) -> VecDeque<RestCheck> {
    moves
        .iter()
        .zip(firsts)
        .filter(|(m, _)| m.kind == crate::motion::MoveKind::Approach && m.transfer >= 1)
        .filter_map(|(m, &segment)| {
            let node = plan.path.get(m.transfer)?;
            Some(RestCheck {
                segment,
                transfer: m.transfer,
                pose: cell_ipc::Pose::from_isometry(&node.world),
            })
        })
        .collect()
}

/// The `planned` event of `report` (a plan with its motion) in `segments` segments, with
/// the runners-up's costs and `note` after the summary.
fn planned_event(
    r: &cell_ipc::PlacementRequest,
    report: &crate::plan::PlanReport,
    runners_up: &[f64],
    segments: usize,
    note: &str,
) -> PlanEvent {
    let (Ok(plan), Some(Ok(motion))) = (&report.plan, &report.motion) else {
        return event(r, PlanEventKind::Planned);
    };
    let goal = plan.path.last().map(|n| n.world).unwrap_or_default();
    let mut runner_up_s = [0.0; cell_ipc::RUNNERS_UP];
    for (slot, cost) in runner_up_s.iter_mut().zip(runners_up) {
        *slot = *cost;
    }
    // From the hand, every placement before the goal is one more than the grip needed.
    let regrasps = match report.from_hand {
        true => plan.path.len() - 1,
        false => plan.regrasps(),
    };
    PlanEvent {
        regrasps: regrasps as u32,
        segments: segments as u32,
        duration_s: motion.duration_s(),
        alternatives: 1 + runners_up.len() as u32,
        runner_up_s,
        from_hand: u32::from(report.from_hand),
        part_goal: cell_ipc::Pose::from_isometry(&goal),
        text: FixedText::truncated(&format!(
            "{}{} transfers, {:.2} s of motion{}{note}",
            if report.from_hand {
                "from the hand: a place, then "
            } else {
                ""
            },
            plan.transfers.len(),
            motion.duration_s(),
            cell_ipc::comparison_text(1 + runners_up.len(), runners_up)
        )),
        ..event(r, PlanEventKind::Planned)
    }
}

/// A recovery's or repair's news, for the operator (the planner's stderr, which `cell run` shows) and
/// the recording.
fn recovery_note(arm: &str, log: &mut PlanLog, text: &str, level: Level) {
    eprintln!("planner: {arm}: {text}");
    log.event(Some(arm), text, level);
}

/// What an abort that names a joint says of it: " (J2 0.0123 rad from its goal, moving at
/// 0.0004 rad/s)", or nothing.
fn joint_detail(reason: FailureReason, state: &JointState) -> String {
    let j = state.abort_joint as usize;
    if !(1..=6).contains(&j) {
        return String::new();
    }
    match reason {
        FailureReason::GoalToleranceViolated => format!(
            " (J{j} {:.4} rad from its goal, moving at {:.4} rad/s, after the goal time)",
            state.abort_error,
            state.velocities_rad_s[j - 1].abs()
        ),
        FailureReason::PathTolerance => {
            format!(" (J{j} {:.4} rad off its path)", state.abort_error)
        }
        _ => String::new(),
    }
}
