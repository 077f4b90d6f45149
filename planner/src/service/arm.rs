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

use cell_ipc::RECOVERY_PLAN_IDS;

use super::watch::{Progress, RemoteLink, process_alive, reused_plan_id};
use super::world::{self, NoStart};
use super::{
    EXECUTOR_TIMEOUT, LOOKAHEAD_SEGMENTS, PROGRESS_PERIOD, PlanServer, Request, end_with_failure,
    event, failed, goal, segments,
};
use crate::graph::PartPlan;
use crate::plan::{BlockMoves, PlanFailure, PlanRequest, RequestPlanner, TablePose};
use crate::viz::{Level, PlanLog, PlanView};

struct Execution {
    /// The client's request; `None` for the cell's own recovery (a held part put down).
    request: Option<Request>,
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

pub(super) struct Arm {
    pub(super) name: String,
    /// For an arm on another host (`bridge.remote_arms`): its link.
    link: Option<RemoteLink>,
    planner: RequestPlanner,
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
    /// Plans compared by cost per request (`planner.alternatives`).
    alternatives: usize,
    /// The in-flight repair tests' hook ([`crate::plan::BLOCK_MOVE_ENV`]).
    block: Option<BlockMoves>,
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
        Ok(Arm {
            name: arm.name.clone(),
            link,
            planner: RequestPlanner::new(config, robot.clone(), arm)
                .with_timeout(Duration::from_secs_f64(config.planner.plan_timeout_s)),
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
            alternatives: config.planner.alternatives as usize,
            plan_from_hand: config.planner.held_part == "plan_from_hand",
            block: BlockMoves::from_env().map_err(anyhow::Error::msg)?,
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
        self.drop_cancelled(log);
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
        if !alive {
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
            self.recover(plans, log);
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

    fn start(&mut self, plans: &PlanServer, request: Request, log: &mut PlanLog) {
        let r = *request.payload();
        let own = (r.request_id & RECOVERY_PLAN_IDS != 0).then(|| {
            format!(
                "request id {} is in the range the cell keeps for its own plans (2^62 and up); use a smaller one",
                r.request_id
            )
        });
        let mut plan_request = segments::plan_request(&r);
        // Where the part is when the hand holds it: the plan starts from the grip.
        let mut from_hand = None;
        let refused = match own.or_else(|| reused_plan_id(self.latest, r.request_id, &self.name)) {
            Some(text) => Some(text),
            None if r.starts_from_world() => match self.world_start(&r) {
                Ok(Some((start, kind))) => {
                    plan_request.start = start;
                    plan_request.start_kind = kind;
                    None
                }
                Ok(None) => {
                    let held = self.latest.unwrap_or_default().part_pose.to_isometry();
                    plan_request.start.x_m = held.translation.x;
                    plan_request.start.y_m = held.translation.y;
                    from_hand = Some(held);
                    None
                }
                Err(text) => Some(text),
            },
            None => None,
        };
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
        let start_q = self
            .latest
            .map(|s| s.commanded_positions_rad)
            .unwrap_or(self.planner.cell.home);
        if from_hand.is_none() && self.alternatives <= 1 {
            self.start_streamed(plans, request, &plan_request, &start_q, log);
            return;
        }
        let object = r.object.to_display().to_string();
        let began = Instant::now();
        let compared = match &from_hand {
            Some(held) => self
                .planner
                .plan_held(&object, r.object_scale, &plan_request, &start_q, held)
                .map(|report| vec![(0, report)]),
            None => self.planner.alternatives_from(
                &object,
                r.object_scale,
                &plan_request,
                (true, &start_q),
                self.alternatives,
            ),
        };
        let plan_time_s = began.elapsed().as_secs_f64();
        // The cheapest first; the runners-up are kept for their cost only.
        let compared = compared.map(|reports| {
            let mut reports = reports.into_iter().map(|(_, r)| r);
            let first = reports.next();
            let costs: Vec<f64> = reports
                .filter_map(|r| Some(r.motion?.ok()?.duration_s()))
                .collect();
            (first, costs)
        });
        let compared = match compared {
            Ok((Some(report), costs)) => Ok((report, costs)),
            // (Not reached: the comparison always returns the first search's report.)
            Ok((None, _)) => Err((
                FailureReason::Internal,
                "the planner compared no plans".to_string(),
            )),
            Err(e) => Err((FailureReason::UnknownObject, e.to_string())),
        };
        let (report, runners_up) = match compared {
            Ok(found) => found,
            Err((reason, text)) => {
                end_with_failure(
                    plans,
                    log,
                    Some(&self.name),
                    &request,
                    (PlanEventKind::Failed, reason),
                    &text,
                );
                return;
            }
        };
        let part_start = match from_hand {
            Some(held) => Some(held),
            None => self.part_start(&plan_request, &report),
        };
        let (plan, motion, part_start) = match (&report.plan, &report.motion, part_start) {
            (Ok(plan), Some(Ok(motion)), Some(part_start)) => (plan, motion, part_start),
            _ => {
                self.unplanned(plans, &request, &plan_request, &report, part_start, log);
                return;
            }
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
            ..planned_event(&r, &report, &runners_up, segments.len(), "")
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
            runner_up_s: &runners_up,
            ..self.view(r.request_id, &plan_request, &report, Some(part_start))
        });
    }

    /// Starts `request` streamed: its first move goes to the executor as soon as the
    /// sequence is found and that move is planned and checked; the rest is planned while
    /// it runs, each piece after the one before, and a piece that fails is repaired from
    /// where the arm and the part will be (see [`crate::plan::MotionStream`]). When no
    /// repair is found, the arm stops on its checked path and the task ends with why.
    fn start_streamed(
        &mut self,
        plans: &PlanServer,
        request: Request,
        plan_request: &PlanRequest,
        start_q: &crate::kinematics::Joints,
        log: &mut PlanLog,
    ) {
        let r = *request.payload();
        let object = r.object.to_display().to_string();
        let began = Instant::now();
        let started =
            self.planner
                .stream(&object, r.object_scale, plan_request, start_q, self.block);
        let (mut stream, first) = match started {
            Ok(Ok(started)) => started,
            Ok(Err(report)) => {
                let part_start = self.part_start(plan_request, &report);
                self.unplanned(plans, &request, plan_request, &report, part_start, log);
                return;
            }
            Err(e) => {
                end_with_failure(
                    plans,
                    log,
                    Some(&self.name),
                    &request,
                    (PlanEventKind::Failed, FailureReason::UnknownObject),
                    &e.to_string(),
                );
                return;
            }
        };
        let first_move_s = began.elapsed().as_secs_f64();
        let part = segments::PartAt {
            object: r.object,
            scale: r.object_scale,
            pose: stream.plan.path[0].world,
        };
        let (mut segments, mut firsts) = (Vec::new(), Vec::new());
        segments::append_segments(&mut segments, &mut firsts, r.request_id, &first);
        // A request from the world state moves the part where the scene has it.
        if !r.starts_from_world() {
            segments::set_part(&mut segments, &part);
        }
        let mut exe = self.execution_of(Some(request), r, segments);
        exe.open = true;
        self.execution = Some(exe);
        if let Err(e) = self.stream(plans, log) {
            eprintln!("planner: warning: {e:#}");
        }
        // The rest, planned while the first move runs.
        let mut ended = None;
        while let Some(piece) = stream.next(&self.planner.cell) {
            let Some(exe) = self.execution.as_mut() else {
                // The plan ended meanwhile (its executor refused it or went away).
                return;
            };
            match piece {
                Ok(moves) => {
                    segments::append_segments(&mut exe.segments, &mut firsts, r.request_id, &moves);
                }
                Err(failure) => {
                    ended = Some(failure);
                    break;
                }
            }
        }
        for repair in &stream.repairs {
            let text = format!(
                "request {}: {}; re-planned in flight from where the part rests then, the arm going on meanwhile",
                r.request_id, repair.failure
            );
            recovery_note(&self.name, log, &text, Level::Warn);
        }
        if let Some(failure) = ended {
            let reason = match &failure {
                crate::plan::StreamFailure::Repair { search, .. } => {
                    plan_failure_reason(&Err(search.clone()))
                }
                crate::plan::StreamFailure::Motion(_) => FailureReason::GraphDisconnected,
            };
            let text =
                format!("stopped on its checked path, no repair ahead of the arm: {failure}");
            self.stop_executor();
            self.abort(plans, log, reason, &text);
            return;
        }
        let repairs = stream.repairs.len();
        let report = stream.finish();
        let (Ok(plan), Some(Ok(motion)), Some(exe)) =
            (&report.plan, &report.motion, self.execution.as_mut())
        else {
            return;
        };
        let note = match repairs {
            0 => format!(", first move out after {:.1} ms", first_move_s * 1e3),
            n => format!(
                ", first move out after {:.1} ms, repaired in flight {n}×",
                first_move_s * 1e3
            ),
        };
        let planned = PlanEvent {
            plan_time_s: began.elapsed().as_secs_f64(),
            ..planned_event(&r, &report, &[], exe.segments.len(), &note)
        };
        exe.open = false;
        exe.durations = segments::durations(&exe.segments);
        exe.part_goal = planned.part_goal;
        exe.rest_checks = rest_checks(&motion.moves, &firsts, plan);
        if let Some(request) = &exe.request {
            let _ = plans.respond(request, &planned);
        }
        let part_start = plan.path.first().map(|n| n.world);
        log.plan(&self.view(r.request_id, plan_request, &report, part_start));
    }

    /// Where the part starts in `report`'s plan: the request's start placement at its
    /// table pose; `None` for a start placement that does not exist (the plan failed).
    fn part_start(
        &self,
        plan_request: &PlanRequest,
        report: &crate::plan::PlanReport,
    ) -> Option<nalgebra::Isometry3<f64>> {
        let start = plan_request.start;
        let starts_in = match plan_request.start_kind {
            crate::placement::PlacementKind::Planar => &report.part.planar,
            crate::placement::PlacementKind::Pin => &report.part.pin,
        };
        starts_in.get(start.placement).map(|p| {
            PartPlan::world_pose(
                p,
                start.x_m,
                start.y_m,
                start.yaw_rad,
                self.planner.cell.fixtures.table_surface_z_m,
            )
        })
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
        }
    }

    /// Puts down the part an aborted task left in the hand: into the nearest planar
    /// placement the grip reaches, then home (the cell's own plan, no client's). When no
    /// spot is found the part stays held and says so; a task without `from` is then
    /// refused until an operator takes the part.
    fn recover(&mut self, plans: &PlanServer, log: &mut PlanLog) {
        let Some(state) = self.latest else {
            return;
        };
        let object = state.part_object.to_display().to_string();
        let t = Instant::now();
        let part = match self.planner.part(&object, state.part_scale) {
            Ok((part, _)) => part,
            Err(e) => {
                let text = format!("recovery: the held part `{object}` cannot be modelled: {e}");
                recovery_note(&self.name, log, &text, Level::Error);
                return;
            }
        };
        let cell = &self.planner.cell;
        let q = state.commanded_positions_rad;
        let part_world = state.part_pose.to_isometry();
        let Some(down) = crate::motion::put_down(&part, cell, &cell.world, &q, &part_world) else {
            let text = format!(
                "recovery: no planar or pin placement within reach of the grip on `{object}`; the part stays in the hand until an operator takes it"
            );
            recovery_note(&self.name, log, &text, Level::Error);
            return;
        };
        // The cell's own plan ids: above any client's, one per executor tick.
        let plan_id = RECOVERY_PLAN_IDS | state.tick;
        let (segments, _) = segments::to_segments(plan_id, &down.motion, None);
        let at = down.part_world.translation.vector;
        let text = format!(
            "recovery: putting the held `{object}` down in {} placement {} at [{:.3}, {:.3}, {:.3}] m ({:.1} ms to plan, {:.1} s of motion)",
            down.kind.name(),
            down.placement,
            at.x,
            at.y,
            at.z,
            t.elapsed().as_secs_f64() * 1e3,
            down.motion.duration_s()
        );
        recovery_note(&self.name, log, &text, Level::Warn);
        let payload = cell_ipc::PlacementRequest {
            request_id: plan_id,
            arm: FixedText::truncated(&self.name),
            object: state.part_object,
            object_scale: state.part_scale,
            ..cell_ipc::PlacementRequest::default()
        };
        let mut exe = self.execution_of(None, payload, segments);
        exe.part_goal = cell_ipc::Pose::from_isometry(&down.part_world);
        self.execution = Some(exe);
        if let Err(e) = self.stream(plans, log) {
            eprintln!("planner: warning: {e:#}");
        }
    }

    /// Where request `r`, which names no start, starts: where the arm's part rests.
    /// Where a request without a start starts: the placement its part rests in, or `None`
    /// when the hand holds it (the plan starts from the grip); `Err` with the reason when
    /// it cannot start.
    fn world_start(
        &mut self,
        r: &cell_ipc::PlacementRequest,
    ) -> Result<Option<(TablePose, crate::placement::PlacementKind)>, String> {
        let state = self.latest.unwrap_or_default();
        let object = r.object.to_display().to_string();
        let part = match self.planner.part(&object, r.object_scale) {
            Ok((part, _)) => part,
            Err(e) => return Err(e.to_string()),
        };
        let surface = self.planner.cell.fixtures.table_surface_z_m;
        let pin = self.planner.cell.world.pin_xy_m();
        match world::world_start(&state, r, &part, surface, pin) {
            Ok(start) => Ok(Some(start)),
            Err(NoStart::Held) => Ok(None),
            Err(NoStart::Refused(text)) => Err(text),
            Err(NoStart::Moving) => Err(format!(
                "arm `{}`'s part was still moving after {:.0} s: a task without `from` starts from a part at rest",
                self.name,
                self.stall_timeout.as_secs_f64()
            )),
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
            cell: &self.planner.cell,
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
                let [x, y, z] = state.part_pose.translation_m;
                let text = format!(
                    "recovery done: the part rests at [{x:.3}, {y:.3}, {z:.3}] m ({})",
                    PartStatus::try_from(state.part_status).map_or("unknown", |s| s.name())
                );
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
                self.stop_executor();
                self.abort(plans, log, FailureReason::PartOffGoal, &text);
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
    fn drop_cancelled(&mut self, log: &mut PlanLog) {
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
        if let Some(exe) = self.execution.as_ref()
            && exe.request.as_ref().is_some_and(|r| !r.is_connected())
        {
            let id = exe.payload.request_id;
            self.stop_executor();
            self.execution = None;
            let text = format!("request {id} cancelled by its client: the arm stops on its path");
            log.event(Some(&self.name), &text, Level::Warn);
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
fn plan_failure_reason(plan: &Result<crate::graph::RegraspPlan, PlanFailure>) -> FailureReason {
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
