//! The arm's worker side: a request (or a held part's put-down) handed to the worker
//! ([`Arm::start`], [`Arm::submit`]), and what the arm does with the worker's news ([`super::worker::Outcome`]): a plan found
//! whole goes out at once; a streamed plan's first move goes out and its later pieces are
//! appended as they come; a finished plan is answered `planned` and drawn; a plan that
//! cannot go on is brought to rest on its path; a put-down found for a held part is sent.
//! The other half of [`super::arm::Arm`], which calls [`Arm::route_worker_news`] each loop
//! turn.

use std::time::Instant;

use cell_ipc::{FailureReason, PlanEvent, PlanEventKind, RECOVERY_PLAN_IDS};
use nalgebra::Isometry3;

use super::arm::Arm;
use super::events::{self, PlanServer, Request, failed, planned_event, recovery_note};
use super::execution::{Execution, Planning, rest_checks};
use super::recovery;
use super::segments;
use super::watch::reused_plan_id;
use super::worker::{Job, Outcome};
use crate::motion::{Move, PutDown};
use crate::plan::{PlanReport, PlanRequest};
use crate::viz::{Level, PlanLog, PlanView};

impl Arm {
    /// Hands `request` to the arm's worker, unless its id is refused.
    pub(super) fn start(&mut self, plans: &PlanServer, request: Request, log: &mut PlanLog) {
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
            let ends = (PlanEventKind::Failed, FailureReason::InvalidRequest);
            events::end_with_failure(plans, log, Some(&self.name), &request, ends, &text);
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
    pub(super) fn submit(&mut self, job: Job) {
        let payload = match &job {
            Job::Plan { request, .. } => **request,
            Job::Recover { state } => recovery::payload(&self.name, state),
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
    pub(super) fn route_worker_news(
        &mut self,
        plans: &PlanServer,
        log: &mut PlanLog,
    ) -> anyhow::Result<()> {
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
                        events::end_with_failure(
                            plans,
                            log,
                            Some(&self.name),
                            &request,
                            ends,
                            &text,
                        );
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
                        let Some(request) = self.unless_the_arm_is_taken(request, log) else {
                            continue;
                        };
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
                        let Some(request) = self.unless_the_arm_is_taken(request, log) else {
                            continue;
                        };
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

    /// A plan is planned from the arm at rest; if another's motion (a ROS 2 trajectory) began
    /// on the arm meanwhile, its start is stale: `request` goes back to the front of the
    /// queue, to be planned again once the arm is idle, and the plan is dropped. `request`
    /// back when the arm is free for its plan.
    fn unless_the_arm_is_taken(&mut self, request: Request, log: &mut PlanLog) -> Option<Request> {
        let r = *request.payload();
        let Some(s) = self.latest else {
            return Some(request);
        };
        if s.active_plan_id == 0 || s.active_plan_id == r.request_id {
            return Some(request);
        }
        let text = format!(
            "request {} waits: the arm began motion {} (not this planner's) while it was planned; it is planned again once the arm is idle",
            r.request_id, s.active_plan_id
        );
        recovery_note(&self.name, log, &text, Level::Info);
        self.planning = None;
        self.queue.push_front(request);
        None
    }

    /// The running plan's first segment was refused while another's motion runs on the
    /// arm (`text` says how): the plan is dropped and its request planned again once the
    /// arm is idle.
    pub(super) fn plan_again(&mut self, text: &str, log: &mut PlanLog) {
        let Some(request) = self.execution.take().and_then(|e| e.request) else {
            return;
        };
        let id = request.payload().request_id;
        let note = format!(
            "request {id} waits: its first segment was refused ({text}): another's motion began on the arm (not this planner's) while it was planned; it is planned again once the arm is idle"
        );
        recovery_note(&self.name, log, &note, Level::Info);
        if self
            .planning
            .as_ref()
            .is_some_and(|p| p.payload.request_id == id)
        {
            self.planning = None;
        }
        self.queue.push_front(request);
    }

    /// Executes `request`'s plan, found whole: every segment is known before the first
    /// goes out.
    fn execute_whole(
        &mut self,
        plans: &PlanServer,
        request: Request,
        (plan_request, report, runners_up): (&PlanRequest, &PlanReport, &[f64]),
        plan_time_s: f64,
        part_start: Isometry3<f64>,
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
        let mut exe = Execution::new(Some(request), r, segments, self.latest);
        exe.part_goal = planned.part_goal;
        exe.rest_checks = rest_checks(&motion.moves, &firsts, plan);
        if let Some(request) = &exe.request {
            let _ = plans.respond(request, &planned);
        }
        // The first segments go out before the plan is drawn, so logging adds nothing to
        // the time to first motion.
        self.send(exe, plans, log);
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
        moves: &[Move],
        part_start: Isometry3<f64>,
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
        let mut exe = Execution::new(Some(request), r, segments, self.latest);
        exe.open = true;
        self.send(exe, plans, log);
        if let Some(planning) = self.planning.as_mut() {
            planning.first_move_s = planning.began.elapsed().as_secs_f64();
        }
    }

    /// The streamed plan is complete (`report`): its last segments may say so, and the
    /// client hears it was planned.
    fn streamed(
        &mut self,
        plans: &PlanServer,
        report: &PlanReport,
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
        report: &PlanReport,
        part_start: Option<Isometry3<f64>>,
        log: &mut PlanLog,
    ) {
        let r = *request.payload();
        let text = report.reason().unwrap_or_default();
        let reason = events::plan_failure_reason(&report.plan);
        let _ = plans.respond(request, &failed(&r, PlanEventKind::Failed, reason, &text));
        log.plan(&self.view(r.request_id, plan_request, report, part_start));
    }

    /// Executes the put-down the worker `found` for the recovery under way.
    fn put_down(
        &mut self,
        plans: &PlanServer,
        found: Result<(PutDown, f64), String>,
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
        let (exe, text) = recovery::put_down(payload, &down, plan_ms, self.latest);
        recovery_note(&self.name, log, &text, Level::Warn);
        self.send(exe, plans, log);
    }

    /// What the log draws of a finished plan.
    fn view<'a>(
        &'a self,
        request_id: u64,
        request: &'a PlanRequest,
        report: &'a PlanReport,
        part_start: Option<Isometry3<f64>>,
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
}
