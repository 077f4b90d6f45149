//! Each arm's planning on a thread of its own (#23): the service loop hands the arm's
//! worker a request (or a held part to put down), and the worker sends back what it finds
//! as it finds it — a streamed plan's first move, each later piece, the finished plan —
//! waking the loop each time. The loop only routes: requests in, events out, segments to
//! the executor, states in; one arm's long plan delays no other arm's.

use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use cell_ipc::services::{self, Wake};
use cell_ipc::{FailureReason, JointState, PlacementRequest, ServiceNames};
use nalgebra::Isometry3;

use super::first_moves::{FirstMovePending, let_first_moves_go};
use super::segments;
use super::world::{self, NoStart};
use crate::cell::CellModel;
use crate::graph::PartPlan;
use crate::motion::{Move, PutDown};
use crate::plan::{BlockMoves, PlanReport, PlanRequest, RequestPlanner, StreamFailure, TablePose};

/// What an arm's worker is asked to do.
pub(super) enum Job {
    /// Plan `request` with the arm as `state` shows it (`None`: no state yet).
    Plan {
        request: Box<PlacementRequest>,
        state: Option<Box<JointState>>,
    },
    /// Find where to put down the part the hand holds in `state`.
    Recover { state: Box<JointState> },
}

/// What a worker found, in the order it found it; every job ends with `Over`.
pub(super) enum Outcome {
    /// The request cannot be planned as asked (its reason and why).
    Refused(FailureReason, String),
    /// No plan: `report` says why.
    Unplanned {
        plan_request: PlanRequest,
        report: PlanReport,
        part_start: Option<Isometry3<f64>>,
    },
    /// A plan found whole (compared alternatives, or one from the hand), with the
    /// runners-up's costs.
    Whole {
        plan_request: PlanRequest,
        report: PlanReport,
        runners_up: Vec<f64>,
        plan_time_s: f64,
        part_start: Isometry3<f64>,
    },
    /// A streamed plan's first move(s), checked: they may go to the executor.
    First {
        plan_request: PlanRequest,
        moves: Vec<Move>,
        part_start: Isometry3<f64>,
    },
    /// The streamed plan's next piece, checked.
    More(Vec<Move>),
    /// A repair in flight, for the operator.
    Repaired(String),
    /// The streamed plan, complete: every move of it went out as `First` and `More`.
    Finished {
        report: PlanReport,
        plan_time_s: f64,
        repairs: usize,
    },
    /// The streamed plan's motion failed ahead of the arm and no repair was found.
    Ended(FailureReason, String),
    /// A held part's put-down (with the ms it took to plan), or why there is none.
    Recovery(Result<(PutDown, f64), String>),
    Over,
}

/// What a worker needs of its arm's settings.
pub(super) struct Settings {
    pub name: String,
    pub alternatives: usize,
    pub stall_timeout: Duration,
    /// One period of the executor's loop: how long a first move that went out keeps the
    /// workers' later pieces waiting.
    pub executor_tick: Duration,
    pub block: Option<BlockMoves>,
}

/// The service loop's handle on one arm's worker thread.
pub(super) struct Worker {
    jobs: Option<Sender<(u64, Job)>>,
    outcomes: Receiver<(u64, Outcome)>,
    next_job: u64,
    thread: Option<JoinHandle<()>>,
    /// The arm's cell model, shared with the worker's planner (for drawing plans).
    pub cell: Arc<CellModel>,
}

impl Worker {
    /// Starts the worker of `planner`'s arm; it wakes the service loop of `names`.
    pub fn start(
        planner: RequestPlanner,
        settings: Settings,
        names: &ServiceNames,
    ) -> anyhow::Result<Self> {
        let (jobs, inbox) = channel::<(u64, Job)>();
        let (outbox, outcomes) = channel();
        let cell = planner.cell.clone();
        let names = names.clone();
        let arm = settings.name.clone();
        let name = format!("planner-{arm}");
        // The wake-up is made on the worker's own thread (iceoryx2 ports stay on theirs);
        // the first message says whether that worked.
        let (ready, started) = channel::<Result<(), String>>();
        let thread = std::thread::Builder::new()
            .name(name.clone())
            .spawn(move || {
                let wake = services::create_node(&names.node(&name))
                    .and_then(|node| Ok((services::planner_wake(&node, &names)?, node)));
                let (wake, _node) = match wake {
                    Ok(wake) => {
                        let _ = ready.send(Ok(()));
                        wake
                    }
                    Err(e) => {
                        let _ = ready.send(Err(e.to_string()));
                        return;
                    }
                };
                serve(planner, &settings, &inbox, &outbox, &wake);
            })?;
        match started.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => anyhow::bail!("the planning worker of arm `{arm}`: {e}"),
            Err(_) => anyhow::bail!("the planning worker of arm `{arm}` ended at its start"),
        }
        Ok(Self {
            jobs: Some(jobs),
            outcomes,
            next_job: 1,
            thread: Some(thread),
            cell,
        })
    }

    /// Hands the worker `job`; returns its id, which its outcomes carry.
    pub fn submit(&mut self, job: Job) -> anyhow::Result<u64> {
        let id = self.next_job;
        self.next_job += 1;
        let sent = self.jobs.as_ref().map(|jobs| jobs.send((id, job)));
        match sent {
            Some(Ok(())) => Ok(id),
            _ => anyhow::bail!("the planning worker has stopped (it panicked: see above)"),
        }
    }

    /// The next outcome the worker sent, if any; `Err` once the worker is gone.
    pub fn next(&self) -> anyhow::Result<Option<(u64, Outcome)>> {
        match self.outcomes.try_recv() {
            Ok(outcome) => Ok(Some(outcome)),
            Err(TryRecvError::Empty) => Ok(None),
            Err(TryRecvError::Disconnected) => {
                anyhow::bail!("the planning worker has stopped (it panicked: see above)")
            }
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Closing the job channel ends the worker after the job under way.
        self.jobs = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The worker's loop: each job to its end, each outcome sent and the service woken.
fn serve(
    mut planner: RequestPlanner,
    settings: &Settings,
    inbox: &Receiver<(u64, Job)>,
    outbox: &Sender<(u64, Outcome)>,
    wake: &Wake,
) {
    while let Ok((id, job)) = inbox.recv() {
        let mut send = |outcome| {
            let _ = outbox.send((id, outcome));
            wake.notify();
        };
        match job {
            Job::Plan { request, state } => plan(
                &mut planner,
                settings,
                &request,
                state.map(|s| *s),
                &mut send,
            ),
            Job::Recover { state } => send(Outcome::Recovery(put_down(&mut planner, &state))),
        }
        send(Outcome::Over);
    }
}

/// Plans `r` (from the arm's `state`), streamed when it compares no alternatives and does
/// not start in the hand.
fn plan(
    planner: &mut RequestPlanner,
    settings: &Settings,
    r: &PlacementRequest,
    state: Option<JointState>,
    send: &mut impl FnMut(Outcome),
) {
    // Until the first move is out (or the request ends without one).
    let first_move = FirstMovePending::new();
    let mut plan_request = segments::plan_request(r);
    // Where the part is when the hand holds it: the plan starts from the grip.
    let mut from_hand = None;
    if r.starts_from_world() {
        match world_start(planner, settings, r, state.unwrap_or_default()) {
            Ok(Some((start, kind))) => {
                plan_request.start = start;
                plan_request.start_kind = kind;
            }
            Ok(None) => {
                let held = state.unwrap_or_default().part_pose.to_isometry();
                plan_request.start.x_m = held.translation.x;
                plan_request.start.y_m = held.translation.y;
                from_hand = Some(held);
            }
            Err(text) => return send(Outcome::Refused(FailureReason::InvalidRequest, text)),
        }
    }
    let start_q = state.map_or(planner.cell.home, |s| s.commanded_positions_rad);
    let object = r.object.to_display().to_string();
    let began = Instant::now();
    if from_hand.is_none() && settings.alternatives <= 1 {
        return stream(
            planner,
            settings,
            r,
            (&plan_request, &start_q),
            first_move,
            send,
        );
    }
    let compared = match &from_hand {
        Some(held) => planner
            .plan_held(&object, r.object_scale, &plan_request, &start_q, held)
            .map(|report| vec![(0, report)]),
        None => planner.alternatives_from(
            &object,
            r.object_scale,
            &plan_request,
            (true, &start_q),
            settings.alternatives,
        ),
    };
    let plan_time_s = began.elapsed().as_secs_f64();
    let mut reports = match compared {
        Ok(reports) => reports.into_iter().map(|(_, report)| report),
        Err(e) => {
            return send(Outcome::Refused(
                FailureReason::UnknownObject,
                e.to_string(),
            ));
        }
    };
    // The cheapest first (the comparison always returns the first search's report); the
    // runners-up are kept for their cost only.
    let Some(report) = reports.next() else {
        let text = "the planner compared no plans".to_string();
        return send(Outcome::Refused(FailureReason::Internal, text));
    };
    let runners_up = reports
        .filter_map(|r| Some(r.motion?.ok()?.duration_s()))
        .collect();
    let part_start = match from_hand {
        Some(held) => Some(held),
        None => part_start(&planner.cell, &plan_request, &report),
    };
    match (report.success(), report.motion.is_some(), part_start) {
        (true, true, Some(part_start)) => send(Outcome::Whole {
            plan_request,
            report,
            runners_up,
            plan_time_s,
            part_start,
        }),
        _ => send(Outcome::Unplanned {
            plan_request,
            report,
            part_start,
        }),
    }
}

/// [`plan`] streamed: the first move goes out as soon as it is checked, then each piece
/// after it (see [`crate::plan::MotionStream`]).
fn stream(
    planner: &mut RequestPlanner,
    settings: &Settings,
    r: &PlacementRequest,
    (plan_request, start_q): (&PlanRequest, &crate::kinematics::Joints),
    first_move: FirstMovePending,
    send: &mut impl FnMut(Outcome),
) {
    let began = Instant::now();
    let object = r.object.to_display().to_string();
    let started = planner.stream(
        &object,
        r.object_scale,
        plan_request,
        start_q,
        settings.block,
    );
    let (mut stream, moves) = match started {
        Ok(Ok(started)) => started,
        Ok(Err(report)) => {
            let part_start = part_start(&planner.cell, plan_request, &report);
            return send(Outcome::Unplanned {
                plan_request: *plan_request,
                report,
                part_start,
            });
        }
        Err(e) => {
            return send(Outcome::Refused(
                FailureReason::UnknownObject,
                e.to_string(),
            ));
        }
    };
    send(Outcome::First {
        plan_request: *plan_request,
        moves,
        part_start: stream.plan.path[0].world,
    });
    first_move.sent(settings.executor_tick);
    // The rest, planned while the first move runs (other arms' first moves first).
    while let Some(piece) = {
        let_first_moves_go();
        stream.next(&planner.cell)
    } {
        match piece {
            Ok(moves) => send(Outcome::More(moves)),
            Err(failure) => {
                report_repairs(&stream.repairs, r.request_id, send);
                let reason = match &failure {
                    StreamFailure::Repair { search, .. } => {
                        super::events::plan_failure_reason(&Err(search.clone()))
                    }
                    StreamFailure::Motion(_) => FailureReason::GraphDisconnected,
                };
                let text =
                    format!("stopped on its checked path, no repair ahead of the arm: {failure}");
                return send(Outcome::Ended(reason, text));
            }
        }
    }
    report_repairs(&stream.repairs, r.request_id, send);
    let repairs = stream.repairs.len();
    send(Outcome::Finished {
        report: stream.finish(),
        plan_time_s: began.elapsed().as_secs_f64(),
        repairs,
    });
}

fn report_repairs(
    repairs: &[crate::plan::Repair],
    request_id: u64,
    send: &mut impl FnMut(Outcome),
) {
    for repair in repairs {
        send(Outcome::Repaired(format!(
            "request {request_id}: {}; re-planned in flight from where the part rests then, the arm going on meanwhile",
            repair.failure
        )));
    }
}

/// Where the part starts in `report`'s plan: the request's start placement at its table
/// pose; `None` for a start placement that does not exist (the plan failed).
pub(super) fn part_start(
    cell: &CellModel,
    plan_request: &PlanRequest,
    report: &PlanReport,
) -> Option<Isometry3<f64>> {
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
            cell.fixtures.table_surface_z_m,
        )
    })
}

/// Where a request without a start starts: the placement its part rests in, or `None`
/// when the hand holds it (the plan starts from the grip); `Err` with the reason when it
/// cannot start.
fn world_start(
    planner: &mut RequestPlanner,
    settings: &Settings,
    r: &PlacementRequest,
    state: JointState,
) -> Result<Option<(TablePose, crate::placement::PlacementKind)>, String> {
    let object = r.object.to_display().to_string();
    let part = match planner.part(&object, r.object_scale) {
        Ok((part, _)) => part,
        Err(e) => return Err(e.to_string()),
    };
    let surface = planner.cell.fixtures.table_surface_z_m;
    let pin = planner.cell.world.pin_xy_m();
    match world::world_start(&state, r, &part, surface, pin) {
        Ok(start) => Ok(Some(start)),
        Err(NoStart::Held) => Ok(None),
        Err(NoStart::Refused(text)) => Err(text),
        Err(NoStart::Moving) => Err(format!(
            "arm `{}`'s part was still moving after {:.0} s: a task without `from` starts from a part at rest",
            settings.name,
            settings.stall_timeout.as_secs_f64()
        )),
    }
}

/// Where the part the hand holds in `state` can be put down: into the nearest planar or
/// pin placement the grip reaches.
fn put_down(planner: &mut RequestPlanner, state: &JointState) -> Result<(PutDown, f64), String> {
    let object = state.part_object.to_display().to_string();
    let t = Instant::now();
    let part = match planner.part(&object, state.part_scale) {
        Ok((part, _)) => part,
        Err(e) => {
            return Err(format!(
                "recovery: the held part `{object}` cannot be modelled: {e}"
            ));
        }
    };
    let cell = &planner.cell;
    let q = state.commanded_positions_rad;
    let part_world = state.part_pose.to_isometry();
    match crate::motion::put_down(&part, cell, &cell.world, &q, &part_world) {
        Some(down) => Ok((down, t.elapsed().as_secs_f64() * 1e3)),
        None => Err(format!(
            "recovery: no planar or pin placement within reach of the grip on `{object}`; the part stays in the hand until an operator takes it"
        )),
    }
}
