//! `cell-ros`: the cell's face towards ROS 2 (see the crate's documentation and the
//! README's "From ROS 2"). `cell run` starts it when the cell file says `[ros] enabled`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use cell_config::Cell;
use clap::Parser;

#[derive(Parser)]
#[command(
    name = "cell-ros",
    version,
    about = "Shows a regrasp cell to ROS 2 over DDS: /joint_states and the arms' speed scaling and grippers"
)]
struct Args {
    /// Cell file; the embedded default cell when omitted. Its [ros] section says the
    /// domain, the interface and the rate.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Service name root.
    #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
    root: String,
    /// Print the REP-2011 type hash of every type the face uses, and exit.
    #[arg(long)]
    type_hashes: bool,
}

fn options(args: &Args) -> anyhow::Result<cell_ros::Options> {
    let cell = Cell::load(args.config.as_deref())?;
    let ros = &cell.config.ros;
    let Ok(interface) = ros.interface.parse() else {
        bail!("ros.interface `{}` is not an IPv4 address", ros.interface);
    };
    let arms = cell.arm_names();
    let robot = cell_robot::RobotModel::for_cell(&cell)?;
    let r = &cell.config.robot;
    Ok(cell_ros::Options {
        root: args.root.clone(),
        namespaces: arms
            .iter()
            .map(|a| ros.controller_namespace.replace("{arm}", a))
            .collect(),
        arms,
        domain_id: ros.domain_id,
        interface,
        joint_state_rate_hz: ros.joint_state_rate_hz,
        executor_rate_hz: cell.config.executor.rate_hz,
        control: if ros.control == "when_idle" {
            cell_ros::follow::Control::WhenIdle
        } else {
            cell_ros::follow::Control::Off
        },
        limits: cell_planner::motion::timing::TimingLimits {
            speed_rad_s: robot.velocity_limits(),
            accel_rad_s2: r.acceleration_limits_rad_s2,
            jerk_rad_s3: r.jerk_limits_rad_s3,
            min_interval_s: cell.config.executor.min_waypoint_interval_s,
        },
    })
}

fn main() -> ExitCode {
    let args = Args::parse();
    if args.type_hashes {
        for (name, hash) in cell_ros::type_hash::face_types() {
            println!("{name} {hash}");
        }
        return ExitCode::SUCCESS;
    }
    match options(&args).and_then(|o| cell_ros::run(&o)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cell-ros: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
