//! The planner process's service loop (DESIGN §1): serves `cell/plan`, plans each request
//! for its arm, and streams the segments to that arm's executor with bounded look-ahead.
//!
//! Every request gets a stream of `PlanEvent`s: accepted → planned (or failed) →
//! executing (progress) → done, or aborted with a reason. Requests for one arm run one
//! after the other, planned on the arm's own worker thread ([`worker`]); arms are
//! independent.

mod arm;
mod goal;
mod rest;
pub mod segments;
mod watch;
mod worker;
mod world;

use std::time::Duration;

use cell_config::CellConfig;
use cell_ipc::services::{self, Active, RequestServer};
use cell_ipc::{
    FailureReason, FixedText, PlacementRequest, PlanEvent, PlanEventKind, ServiceNames,
};
use cell_robot::RobotModel;
use iceoryx2::node::Node;
use iceoryx2::prelude::WaitSetBuilder;

use crate::viz::{Level, PlanLog};
use arm::Arm;

/// Segments sent ahead of the one executing.
pub const LOOKAHEAD_SEGMENTS: usize = 3;
/// An executor whose state has not advanced for this long is gone if its process is, and
/// frozen or starved (given the stall timeout) if not.
pub const EXECUTOR_TIMEOUT: Duration = Duration::from_millis(50);
/// Progress events at most this often.
const PROGRESS_PERIOD: Duration = Duration::from_millis(500);

type PlanServer = RequestServer<PlacementRequest, PlanEvent>;
type Request = Active<PlacementRequest, PlanEvent>;

fn event(request: &PlacementRequest, kind: PlanEventKind) -> PlanEvent {
    PlanEvent::new(request.request_id, kind)
}

fn failed(
    request: &PlacementRequest,
    kind: PlanEventKind,
    reason: FailureReason,
    text: &str,
) -> PlanEvent {
    PlanEvent {
        reason: reason.code(),
        text: FixedText::truncated(text),
        ..event(request, kind)
    }
}

/// Ends `request` with a failed or aborted event, and logs why: "refused" for a request
/// no arm took (`arm` is `None`), "failed" or "aborted" for an arm's.
fn end_with_failure(
    plans: &PlanServer,
    log: &mut PlanLog,
    arm: Option<&str>,
    request: &Request,
    (kind, reason): (PlanEventKind, FailureReason),
    text: &str,
) {
    let r = *request.payload();
    let verb = match (kind, arm) {
        (PlanEventKind::Aborted, _) => "aborted",
        (_, None) => "refused",
        _ => "failed",
    };
    log.event(
        arm,
        &format!("request {} {verb}: {text}", r.request_id),
        Level::Error,
    );
    let _ = plans.respond(request, &failed(&r, kind, reason, text));
}

/// Serves `cell/plan` for every arm of `config` until SIGINT/SIGTERM.
pub fn serve(
    config: &CellConfig,
    robot: &RobotModel,
    names: &ServiceNames,
    node: &Node<services::Ipc>,
    log: &mut PlanLog,
) -> anyhow::Result<()> {
    let plans = services::plan_server(node, names)?;
    // The arms' workers wake the loop when they have news of a plan.
    let wake = services::planner_wake_listener(node, names)?;
    log.scene(config);
    let mut arms = config
        .arms
        .iter()
        .map(|arm| Arm::new(config, robot, node, names, arm))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let waitset = WaitSetBuilder::new().create::<services::Ipc>()?;
    let _plans_guard = waitset.attach_notification(plans.listener())?;
    let _wake_guard = waitset.attach_notification(&wake)?;
    let _tick = waitset.attach_interval(Duration::from_millis(5))?;
    eprintln!(
        "planner: serving `{}` for arms {:?}",
        names.plan(),
        config.arms.iter().map(|a| &a.name).collect::<Vec<_>>()
    );
    let launcher = cell_ipc::supervision::LauncherWatch::from_env();
    services::run_waitset(&waitset, || -> anyhow::Result<()> {
        if let Some(watch) = launcher.filter(|w| w.launcher_gone()) {
            anyhow::bail!("the launcher (pid {}) is gone; stopping", watch.pid());
        }
        plans.drain_wakeups();
        let _ = wake.try_wait(|_| {});
        accept_requests(&plans, &mut arms, config, log)?;
        for arm in &mut arms {
            arm.service(&plans, log)?;
        }
        Ok(())
    })?;
    log.flush();
    Ok(())
}

fn accept_requests(
    plans: &PlanServer,
    arms: &mut [Arm],
    config: &CellConfig,
    log: &mut PlanLog,
) -> anyhow::Result<()> {
    while let Some(request) = plans.receive()? {
        let r = *request.payload();
        if let Err(e) = r.validate() {
            log.at_executor_time(None);
            end_with_failure(
                plans,
                log,
                None,
                &request,
                (PlanEventKind::Failed, FailureReason::InvalidRequest),
                &e.to_string(),
            );
            continue;
        }
        let name = r.arm.to_display();
        let Some(arm) = arms.iter_mut().find(|a| a.name == name) else {
            let known: Vec<&str> = config.arms.iter().map(|a| a.name.as_str()).collect();
            let text = format!("no arm `{name}`; arms: {}", known.join(", "));
            log.at_executor_time(None);
            end_with_failure(
                plans,
                log,
                None,
                &request,
                (PlanEventKind::Failed, FailureReason::UnknownArm),
                &text,
            );
            continue;
        };
        let _ = plans.respond(&request, &event(&r, PlanEventKind::Accepted));
        log.at_executor_time(arm.latest.map(|s| s.time_s));
        log.event(
            Some(&arm.name),
            &format!(
                "request {} accepted: {} from ({:.3}, {:.3}, {:.0}°, P{}) to ({:.3}, {:.3}, {:.0}°, P{})",
                r.request_id,
                r.object.to_display(),
                r.start.x_m,
                r.start.y_m,
                r.start.yaw_rad.to_degrees(),
                r.start.placement_id,
                r.goal.x_m,
                r.goal.y_m,
                r.goal.yaw_rad.to_degrees(),
                r.goal.placement_id
            ),
            Level::Info,
        );
        arm.queue.push_back(request);
    }
    Ok(())
}
