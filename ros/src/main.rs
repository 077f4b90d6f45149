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
    Ok(cell_ros::Options {
        root: args.root.clone(),
        arms: cell.arm_names(),
        domain_id: ros.domain_id,
        interface,
        joint_state_rate_hz: ros.joint_state_rate_hz,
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
