//! `executor`: one arm's motion executor. A fixed-rate control thread drives the simulated
//! IRB140; this thread serves `cell/<arm>/trajectory` and `cell/<arm>/command`: node,
//! services, control thread, serve until SIGINT/SIGTERM.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use cell_config::Cell;
use cell_controller::executor::control_loop::{self, Channels, LoopReport, LoopSettings};
use cell_controller::executor::server::ExecutorServer;
use cell_controller::executor::setup;
use cell_controller::logging::{self, LoggerReport};
use cell_ipc::ServiceNames;
use cell_ipc::services::{self, create_node};
use cell_recording::{LogOverrides, LogSettings};
use cell_robot::GripperModel;
use clap::Parser;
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
    let Some(index) = config.arms.iter().position(|a| a.name == args.arm) else {
        let names: Vec<&str> = config.arms.iter().map(|a| a.name.as_str()).collect();
        bail!(
            "--arm `{}` is not an arm of this cell; arms: {}",
            args.arm,
            names.join(", ")
        );
    };
    let arm = &config.arms[index];
    let rate_hz = args.rate.unwrap_or(config.executor.rate_hz);
    if !(10.0..=2000.0).contains(&rate_hz) {
        bail!("--rate {rate_hz} is outside 10 … 2000 Hz");
    }
    // Before anything of ours exists (the recording file included): one executor per arm
    // and root.
    let names = ServiceNames::new(&args.root);
    let role = format!("executor-{}", args.arm);
    services::claim_root(&names, &[&role])?;
    let robot = cell_robot::RobotModel::for_cell(&cell).context("loading the robot model")?;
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
    let limits = setup::motion_limits(config, &robot, &gripper, &base);
    let (executor, driver) = setup::arm(config, robot, base, index, |why| {
        eprintln!("executor: waiting for the robot controller: {why}");
        true
    })?;
    let node = create_node(&names.node(&role))?;
    let channels = Channels::new(setup::channel_sizes());
    let mut server = ExecutorServer::new(&node, &names, &args.arm, channels.clone(), limits)?;

    let loop_settings = LoopSettings {
        rate_hz,
        realtime_priority: config.executor.realtime_priority,
        cpu: config.executor.cpu,
        low_latency_idle: config.executor.low_latency_idle,
        names: names.clone(),
        arm: args.arm.clone(),
        realtime_section: None,
    };
    let control = control_loop::spawn(executor, driver, loop_settings, channels.clone(), tap)?;
    let paced = if config.executor.driver == "egm" {
        format!(
            "paced by EGM on udp port {}",
            config.executor.egm.port_of(index)
        )
    } else {
        format!("at {rate_hz} Hz, simulated")
    };
    eprintln!(
        "executor: arm `{}` ready {paced} on `{}`",
        args.arm,
        names.trajectory(&args.arm)
    );

    let result = server.serve();
    channels
        .stop
        .store(true, std::sync::atomic::Ordering::Relaxed);
    let report = control_loop::join(control)?;
    // The control thread dropped its tap: the logger drains what is queued, then ends.
    let logged = logger.map(|l| l.join());
    print_report(config, &report, logged);
    Ok(result?)
}

/// The executor's stop lines: its loop's timing and logging, the EGM link's and the
/// gripper's counts, and what went wrong on the way.
fn print_report(
    config: &cell_config::CellConfig,
    report: &LoopReport,
    logged: Option<std::thread::Result<LoggerReport>>,
) {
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
    if config.executor.driver == "egm" {
        let d = report.driver;
        eprintln!(
            "executor: EGM: {} robot messages missed, {} ticks without one, {} malformed and {} foreign datagrams ignored",
            d.missed, d.timeouts, d.malformed, d.foreign
        );
    }
    if let Some(g) = report.gripper {
        eprintln!(
            "executor: gripper: {} requests, {} answers, {} timeouts, {} exceptions; ignored {} malformed bytes, {} bad CRC, {} foreign frames",
            g.requests, g.answers, g.timeouts, g.exceptions, g.malformed, g.bad_crc, g.foreign
        );
    }
    if let Some(Err(_)) = logged {
        eprintln!("executor: warning: the logger thread panicked; the recording may be cut short");
    }
    if report.lost_results > 0 {
        eprintln!(
            "executor: error: {} answers of the control thread were lost",
            report.lost_results
        );
    }
}
