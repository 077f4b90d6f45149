//! `planner`: the regrasp planner process and its offline tools.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use cell_config::Cell;
use cell_planner::cli::{self, PoseCommand};
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "planner",
    version,
    about = "Regrasp planner for the IRB140 cell"
)]
struct Args {
    /// Cell file (TOML); the embedded default cell when omitted.
    #[arg(long, global = true)]
    config: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Flange pose of joint values: prints {"flange": {"translation_m", "rotation_xyzw"}}.
    Fk {
        /// Six joint values in radians, J1 first: "q1,q2,q3,q4,q5,q6".
        #[arg(long, allow_hyphen_values = true)]
        joints: String,
    },
    /// Joint solutions of a flange pose within the joint limits: prints {"solutions": [...]}.
    Ik {
        /// Flange pose in the robot base frame: "x,y,z,qx,qy,qz,qw" (metres, unit quaternion).
        #[arg(long, allow_hyphen_values = true)]
        pose: String,
        /// Only the solution nearest these joint values (radians), for J4/J6 continuity.
        #[arg(long, allow_hyphen_values = true)]
        seed: Option<String>,
    },
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("planner: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: Args) -> anyhow::Result<()> {
    let cell = Cell::load(args.config.as_deref())?;
    let robot = cell.robot_model().context("loading the robot model")?;
    let output = match args.command {
        Command::Fk { joints } => cli::forward(&robot, &joints)?,
        Command::Ik { pose, seed } => cli::inverse(&robot, &PoseCommand { pose, seed })?,
    };
    println!("{output}");
    Ok(())
}
