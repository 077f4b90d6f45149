//! The far end of the IPC round-trip test: a separate process that serves every cell
//! service under a test root. It checks what it receives against the samples and answers
//! with the sample responses (or a marked mismatch), publishes the sample state, and exits
//! after the command (the test sends it last).
//!
//! Usage: ipc-peer ROOT ARM

use std::process::ExitCode;
use std::time::{Duration, Instant};

use cell_ipc::services::{self, create_node};
use cell_ipc::{
    AckStatus, CommandAck, FixedText, PlanEvent, PlanEventKind, SegmentAck, ServiceNames,
};
use cell_tests::samples;
use iceoryx2::prelude::{CallbackProgression, WaitSetBuilder};

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("ipc-peer: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run() -> anyhow::Result<ExitCode> {
    let args: Vec<String> = std::env::args().collect();
    let [_, root, arm] = &args[..] else {
        anyhow::bail!("usage: ipc-peer ROOT ARM");
    };
    let names = ServiceNames::new(root);
    let node = create_node("ipc-peer")?;
    let plan = services::plan_server(&node, &names)?;
    let trajectory = services::trajectory_server(&node, &names, arm)?;
    let command = services::command_server(&node, &names, arm)?;
    let state = services::state_publisher(&node, &names, arm)?;

    let waitset = WaitSetBuilder::new().create::<services::Ipc>()?;
    let _plan_guard = waitset.attach_notification(plan.listener())?;
    let _trajectory_guard = waitset.attach_notification(trajectory.listener())?;
    let _command_guard = waitset.attach_notification(command.listener())?;
    let _tick = waitset.attach_interval(Duration::from_millis(10))?;
    println!("ready");

    let deadline = Instant::now() + Duration::from_secs(20);
    let mut finished = false;
    let mut failure: Option<anyhow::Error> = None;
    waitset.wait_and_process(|_| {
        let step = || -> anyhow::Result<bool> {
            for endpoint_drain in [plan.listener(), trajectory.listener(), command.listener()] {
                let _ = endpoint_drain.try_wait(|_| {});
            }
            state.publish(&samples::joint_state(), true)?;
            while let Some(request) = plan.receive()? {
                if *request.payload() == samples::placement_request() {
                    for event in samples::plan_events() {
                        plan.respond(&request, &event)?;
                    }
                } else {
                    let mut failed =
                        PlanEvent::new(request.payload().request_id, PlanEventKind::Failed);
                    failed.text = FixedText::truncated("peer: request differs from the sample");
                    plan.respond(&request, &failed)?;
                }
            }
            while let Some(request) = trajectory.receive()? {
                let ack = if *request.payload() == samples::segment() {
                    samples::segment_ack()
                } else {
                    let mut ack = SegmentAck::accepted(request.payload());
                    ack.status = AckStatus::Rejected.code();
                    ack.text = FixedText::truncated("peer: segment differs from the sample");
                    ack
                };
                trajectory.respond(&request, &ack)?;
            }
            let mut done = false;
            while let Some(request) = command.receive()? {
                let ack = if *request.payload() == samples::command() {
                    samples::command_ack()
                } else {
                    CommandAck {
                        accepted: 0,
                        text: FixedText::truncated("peer: command differs"),
                        ..samples::command_ack()
                    }
                };
                command.respond(&request, &ack)?;
                done = true;
            }
            Ok(done)
        };
        match step() {
            Ok(true) => {
                finished = true;
                CallbackProgression::Stop
            }
            Ok(false) if Instant::now() < deadline => CallbackProgression::Continue,
            Ok(false) => CallbackProgression::Stop,
            Err(e) => {
                failure = Some(e);
                CallbackProgression::Stop
            }
        }
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    // Give the client a moment to take the last response before the server goes away.
    std::thread::sleep(Duration::from_millis(200));
    Ok(if finished {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    })
}
