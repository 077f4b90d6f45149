//! `executor`: one arm's motion executor. A fixed-rate control thread drives the simulated
//! IRB140; this thread serves `cell/<arm>/trajectory` and `cell/<arm>/command`.

use std::collections::HashMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use cell_config::Cell;
use cell_config::recording::{LogOverrides, LogSettings};
use cell_config::robot::GripperModel;
use cell_controller::executor::control_loop::{
    self, Channels, FromControl, LoopSettings, ToControl,
};
use cell_controller::executor::setup::simulated_arm;
use cell_controller::logging;
use cell_ipc::services::{self, Active, RequestServer, create_node};
use cell_ipc::{
    CommandAck, CommandKind, ExecutorCommand, FixedText, RejectReason, SegmentAck, ServiceNames,
    TrajectorySegment,
};
use clap::Parser;
use iceoryx2::prelude::WaitSetBuilder;
use nalgebra::Isometry3;

#[derive(Parser)]
#[command(
    name = "executor",
    version,
    about = "Motion executor of one arm of the regrasp cell (simulated IRB140)"
)]
struct Args {
    /// Arm name (an [[arm]] of the cell file).
    #[arg(long)]
    arm: String,
    /// Cell file; the embedded default cell when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Control rate (Hz); default from the cell file.
    #[arg(long)]
    rate: Option<f64>,
    /// Service name root (tests use their own).
    #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
    root: String,
    #[command(flatten)]
    log: LogOverrides,
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("executor: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: Args) -> anyhow::Result<()> {
    let cell = Cell::load(args.config.as_deref())?;
    let config = &cell.config;
    let Some(arm) = config.arms.iter().find(|a| a.name == args.arm) else {
        let names: Vec<&str> = config.arms.iter().map(|a| a.name.as_str()).collect();
        bail!(
            "--arm `{}` is not an arm of this cell; arms: {}",
            args.arm,
            names.join(", ")
        );
    };
    let rate_hz = args.rate.unwrap_or(config.executor.rate_hz);
    if !(10.0..=2000.0).contains(&rate_hz) {
        bail!("--rate {rate_hz} is outside 10 … 2000 Hz");
    }
    let robot = cell.robot_model().context("loading the robot model")?;
    let gripper = GripperModel::new(config.gripper.clone());
    let [x, y, z] = arm.base_position_m;
    let base = Isometry3::translation(x, y, z);
    let log_settings = LogSettings::resolve(
        &config.logging,
        &args.log,
        &format!("executor-{}", args.arm),
    )
    .map_err(anyhow::Error::msg)?;
    let logging = logging::start(&log_settings, &args.arm, &robot, &gripper, base, rate_hz)?;
    let (tap, logger) = match logging {
        Some(l) => (Some(l.tap), Some(l.thread)),
        None => (None, None),
    };
    let (executor, driver) = simulated_arm(config, robot, base);
    let names = ServiceNames::new(&args.root);
    let node = create_node(&format!("executor-{}", args.arm))?;
    let trajectory = services::trajectory_server(&node, &names, &args.arm)?;
    let commands = services::command_server(&node, &names, &args.arm)?;

    let channels = Channels::new(2 * services::MAX_SEGMENTS_IN_FLIGHT);
    let loop_settings = LoopSettings {
        rate_hz,
        realtime_priority: config.executor.realtime_priority,
        cpu: config.executor.cpu,
        names: names.clone(),
        arm: args.arm.clone(),
    };
    let control = control_loop::spawn(
        executor,
        Box::new(driver),
        loop_settings,
        channels.clone(),
        tap,
    )?;
    eprintln!(
        "executor: arm `{}` ready at {rate_hz} Hz on `{}`",
        args.arm,
        names.trajectory(&args.arm)
    );

    let result = serve(&trajectory, &commands, &channels);
    channels
        .stop
        .store(true, std::sync::atomic::Ordering::Relaxed);
    let report = control_loop::join(control)?;
    // The control thread dropped its tap: the logger drains what is queued, then ends.
    let logged = logger.map(|l| l.join());
    eprintln!(
        "executor: stopped after {} ticks, {} overruns, max jitter {:.1} µs{}; logged {} samples, dropped {}",
        report.ticks,
        report.overruns,
        report.max_jitter_s * 1e6,
        if report.realtime {
            ""
        } else {
            " (no real-time priority)"
        },
        report.log_samples,
        report.log_dropped,
    );
    if let Some(Err(_)) = logged {
        eprintln!("executor: warning: the logger thread panicked; the recording may be cut short");
    }
    result
}

type Segments = RequestServer<TrajectorySegment, SegmentAck>;
type Commands = RequestServer<ExecutorCommand, CommandAck>;

/// Serves requests until SIGINT/SIGTERM.
fn serve(trajectory: &Segments, commands: &Commands, channels: &Channels) -> anyhow::Result<()> {
    let waitset = WaitSetBuilder::new().create::<services::Ipc>()?;
    let _segments_guard = waitset.attach_notification(trajectory.listener())?;
    let _commands_guard = waitset.attach_notification(commands.listener())?;
    let _tick = waitset.attach_interval(Duration::from_millis(2))?;
    let mut next_id = 0u64;
    let mut open_segments: HashMap<
        u64,
        (Active<TrajectorySegment, SegmentAck>, TrajectorySegment),
    > = HashMap::new();
    let mut open_commands: HashMap<u64, (Active<ExecutorCommand, CommandAck>, u64)> =
        HashMap::new();
    services::run_waitset(&waitset, || -> anyhow::Result<()> {
        trajectory.drain_wakeups();
        commands.drain_wakeups();
        while let Some(request) = trajectory.receive()? {
            next_id += 1;
            let segment = Box::new(*request.payload());
            let header = *segment;
            match channels.to_control.push(ToControl::Segment {
                id: next_id,
                segment,
            }) {
                Ok(()) => {
                    open_segments.insert(next_id, (request, header));
                }
                Err(_) => trajectory.respond(
                    &request,
                    &SegmentAck::rejected(
                        &header,
                        RejectReason::NotReady,
                        "executor busy: too many segments in flight",
                    ),
                )?,
            }
        }
        while let Some(request) = commands.receive()? {
            next_id += 1;
            let command = *request.payload();
            match command.validate() {
                Ok(kind) => push_command(
                    channels,
                    &mut open_commands,
                    next_id,
                    kind,
                    request,
                    command.sequence,
                ),
                Err(e) => commands.respond(&request, &refused(command.sequence, &e.to_string()))?,
            }
        }
        while let Some(output) = channels.from_control.pop() {
            respond(
                trajectory,
                commands,
                output,
                &mut open_segments,
                &mut open_commands,
            )?;
        }
        Ok(())
    })
}

fn refused(sequence: u64, why: &str) -> CommandAck {
    CommandAck {
        sequence,
        accepted: 0,
        mode: cell_ipc::ExecutorMode::Idle.code(),
        text: FixedText::truncated(why),
    }
}

fn push_command(
    channels: &Channels,
    open: &mut HashMap<u64, (Active<ExecutorCommand, CommandAck>, u64)>,
    id: u64,
    kind: CommandKind,
    request: Active<ExecutorCommand, CommandAck>,
    sequence: u64,
) {
    if channels
        .to_control
        .push(ToControl::Command { id, kind })
        .is_ok()
    {
        open.insert(id, (request, sequence));
    }
}

fn respond(
    trajectory: &Segments,
    commands: &Commands,
    output: FromControl,
    open_segments: &mut HashMap<u64, (Active<TrajectorySegment, SegmentAck>, TrajectorySegment)>,
    open_commands: &mut HashMap<u64, (Active<ExecutorCommand, CommandAck>, u64)>,
) -> anyhow::Result<()> {
    match output {
        FromControl::Spent(segment) => drop(segment),
        FromControl::Segment { id, result } => {
            if let Some((request, header)) = open_segments.remove(&id) {
                let ack = match result {
                    Ok(()) => SegmentAck::accepted(&header),
                    Err(why) => {
                        let mut ack = SegmentAck::rejected(&header, why.reason, &why.text);
                        ack.waypoint_index = why.waypoint.map_or(u32::MAX, |w| w as u32);
                        ack.joint_index = why.joint.map_or(u32::MAX, |j| j as u32);
                        ack
                    }
                };
                trajectory.respond(&request, &ack)?;
            }
        }
        FromControl::Command { id, result } => {
            if let Some((request, sequence)) = open_commands.remove(&id) {
                let ack = match result {
                    Ok(mode) => CommandAck {
                        sequence,
                        accepted: 1,
                        mode: mode.code(),
                        text: FixedText::truncated(mode.name()),
                    },
                    Err(why) => refused(sequence, &why),
                };
                commands.respond(&request, &ack)?;
            }
        }
    }
    Ok(())
}
