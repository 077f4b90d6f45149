//! The planner process's service loop (DESIGN §1): serves `cell/plan`, plans each request
//! for its arm, and streams the segments to that arm's executor with bounded look-ahead.
//!
//! Every request gets a stream of `PlanEvent`s: accepted → planned (or failed) →
//! executing (progress) → done, or aborted with a reason. Requests for one arm run one
//! after the other, planned on the arm's own worker thread; arms are independent.
//!
//! Where a request goes, in order:
//! - [`serve`] (this file) takes it from `cell/plan` and queues it on its arm;
//! - [`arm`]: the arm's state machine, a loop turn at a time: start the next request,
//!   stream the running plan, watch the executor, end the plan;
//! - [`worker`]: the arm's planning thread (plan, stream the later pieces, repair in
//!   flight, find a put-down; [`first_moves`] shares the cores between arms), whose news
//!   [`planned`] turns into executions;
//! - [`execution`]: a plan on its way to the executor; [`stream`] advances it;
//! - [`goal`]: is the part where the plan put it; [`rest`]: a plan brought to rest on
//!   its path; [`recovery`]: a held part put down; [`events`]: every text a client or
//!   operator reads;
//! - [`segments`] (plans as trajectory segments), [`watch`] (executor and link),
//!   [`world`] (where the part is) are the leaves.

mod arm;
mod events;
mod execution;
mod first_moves;
mod goal;
mod planned;
mod recovery;
mod rest;
pub mod segments;
mod stream;
mod watch;
mod worker;
mod world;

use std::time::Duration;

use cell_config::CellConfig;
use cell_ipc::services;
use cell_ipc::{FailureReason, PlanEventKind, ServiceNames};
use cell_robot::RobotModel;
use iceoryx2::node::Node;
use iceoryx2::prelude::WaitSetBuilder;

use crate::viz::{Level, PlanLog};
use arm::Arm;
use events::{PlanServer, end_with_failure, event};

/// A running plan brought to rest on its path: the planner's cancelled tasks, and the ROS 2
/// face's cancelled goals.
pub use rest::{RestOnPath, rest_on_path};
pub use stream::LOOKAHEAD_SEGMENTS;
pub use watch::EXECUTOR_TIMEOUT;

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
        log.event(Some(&arm.name), &events::accepted_text(&r), Level::Info);
        arm.queue.push_back(request);
    }
    Ok(())
}
