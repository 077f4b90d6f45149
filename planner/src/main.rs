//! `planner`: the regrasp planner process and its offline tools.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use cell_config::Cell;
use cell_planner::cli::{
    self, PlacementsCommand, PlanCommand, PoseCommand, SupportArg, SupportModeArg,
};
use cell_planner::viz::PlanLog;
use cell_recording::{LogOverrides, LogSettings, LogSink};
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
    /// Stable placements of an object on the table or leaning on the pin.
    Placements {
        /// Built-in object (l el 3t 3ts 3t2s cross t 1t1p) or an .stl/.obj path (metres).
        #[arg(long)]
        object: String,
        /// Scale about the centre of mass (1.0 = 100 %); default from the cell file.
        #[arg(long, allow_hyphen_values = true)]
        scale: Option<f64>,
        #[arg(long, value_enum)]
        support: SupportArg,
        /// Pin length (m); default from the cell file.
        #[arg(long, allow_hyphen_values = true)]
        pin_length: Option<f64>,
        /// Friction coefficient at the pin tip; default from the cell file.
        #[arg(long, allow_hyphen_values = true)]
        mu: Option<f64>,
        /// Set each placement in a physics world (rapier3d) for 3 s and report how far it
        /// moves, under the planner's own model and under the cell file's pin and frictions.
        #[arg(long)]
        physics: bool,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Parallel-jaw grasps of an object, in its object frame.
    Grasps {
        #[arg(long)]
        object: String,
        #[arg(long, allow_hyphen_values = true)]
        scale: Option<f64>,
        /// Rotations about each grasp's jaw axis; default from the cell file.
        #[arg(long, allow_hyphen_values = true)]
        density: Option<u32>,
        #[arg(long)]
        json: bool,
    },
    /// Plan one request offline: sequence, moments, motion, timings.
    /// Exit status: 0 planned, 2 no plan exists (the reason says why), 1 bad input.
    Plan {
        #[arg(long)]
        object: String,
        #[arg(long, allow_hyphen_values = true)]
        scale: Option<f64>,
        /// Start: "x,y,yaw,placement_id" (m, m, rad, planar placement index).
        #[arg(long, allow_hyphen_values = true)]
        from: String,
        /// Goal: "x,y,yaw,placement_id".
        #[arg(long, allow_hyphen_values = true)]
        to: String,
        #[arg(long, value_enum, default_value = "mixed")]
        support: SupportModeArg,
        /// Arm to plan for; the cell's first arm by default.
        #[arg(long)]
        arm: Option<String>,
        /// Plan the sequence only, without joint motion.
        #[arg(long)]
        no_motion: bool,
        #[arg(long)]
        json: bool,
        /// With --json: every move's kind, its geometric path (the knots it was timed
        /// along) and its timed waypoints (t, q, q̇), to check or replay elsewhere.
        #[arg(long, requires = "json", conflicts_with = "no_motion")]
        waypoints: bool,
        /// Find up to K distinct plans (each next one starting another way) and report the
        /// cheapest to execute, with the others' costs.
        #[arg(long, default_value_t = 1)]
        alternatives: usize,
    },
    /// Serve `cell/plan` over iceoryx2 for every arm of the cell until SIGINT/SIGTERM.
    Serve {
        /// Service name root (tests use their own).
        #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
        root: String,
        #[command(flatten)]
        log: LogOverrides,
    },
    /// Log one object's placements, their grasps and its placement graph to rerun, without
    /// the robot (like the paper's placement figures).
    Inspect {
        #[arg(long)]
        object: String,
        #[arg(long, allow_hyphen_values = true)]
        scale: Option<f64>,
        #[arg(long, value_enum, default_value = "mixed")]
        support: SupportModeArg,
        /// The .rrd file to write.
        #[arg(long, default_value = "out/inspect.rrd", conflicts_with = "spawn")]
        out: PathBuf,
        /// Open a viewer instead of writing a file.
        #[arg(long)]
        spawn: bool,
    },
    /// The paper's experiments (§IV): trials at every workspace grid corner, planar vs pin,
    /// optionally sweeping pin length, grasp density or object scale. Writes trials.csv,
    /// summary.csv, grid.csv and PNG plots into --out.
    #[command(args_conflicts_with_subcommands = true)]
    Experiment(ExperimentArgs),
    /// Write an object's mesh (object frame, metres) as binary STL.
    ExportMesh {
        #[arg(long)]
        object: String,
        #[arg(long, allow_hyphen_values = true)]
        scale: Option<f64>,
        #[arg(long)]
        out: PathBuf,
    },
}

/// `planner experiment`'s arguments.
#[derive(clap::Args)]
struct ExperimentArgs {
    #[command(subcommand)]
    action: Option<ExperimentAction>,
    /// "all" or a comma list of built-in names and .stl/.obj paths.
    #[arg(long, default_value = "all")]
    objects: String,
    /// Comma list of intermediate supports to compare: planar, pin, mixed.
    #[arg(long, default_value = "planar,pin")]
    supports: String,
    /// Trials per grid corner; default from the cell file (10, as in the paper).
    #[arg(long)]
    trials: Option<usize>,
    /// Seed of the random start and goal placements and yaws.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Use every N-th grid corner along each axis (1 = all 336).
    #[arg(long, default_value_t = 1)]
    stride: usize,
    /// Setting to sweep; without it the cell file's settings are used.
    #[arg(long, value_enum)]
    sweep: Option<cli::SweepArg>,
    /// Comma list of sweep values (pin length in m, density as a count, scale as a
    /// factor); default: the paper's.
    #[arg(long)]
    values: Option<String>,
    /// Output folder.
    #[arg(long, default_value = "out/experiments")]
    out: PathBuf,
    /// Worker threads; default: one per core.
    #[arg(long)]
    jobs: Option<usize>,
    /// Write the CSV tables only.
    #[arg(long)]
    no_plots: bool,
    /// Run only the I-th of N disjoint slices of the trials (e.g. 3/8), one per
    /// cluster job; join the N folders with `planner experiment merge`.
    #[arg(long, default_value = "1/1")]
    shard: cell_planner::experiment::Shard,
}

#[derive(Subcommand)]
enum ExperimentAction {
    /// Join the --out folders of every shard of one run (`--shard I/N`) into the tables and
    /// plots that run would have written in one go.
    Merge {
        /// The shards' folders, in any order.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder of the merged run.
        #[arg(long)]
        out: PathBuf,
        /// Write the CSV tables only.
        #[arg(long)]
        no_plots: bool,
    },
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("planner: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: Args) -> anyhow::Result<ExitCode> {
    if !matches!(args.command, Command::Serve { .. }) {
        // A tool's output piped into `head` ends when the reader does, quietly, as Unix
        // tools do (Rust ignores SIGPIPE, and `println!` then panics on the closed pipe).
        // SAFETY: restoring a signal's default action before any thread is started.
        unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    }
    let cell = Cell::load(args.config.as_deref())?;
    let robot = cell_robot::RobotModel::for_cell(&cell).context("loading the robot model")?;
    let output = match args.command {
        Command::Serve { root, log } => return serve(&cell, &robot, &root, &log),
        Command::Inspect {
            object,
            scale,
            support,
            out,
            spawn,
        } => inspect(&cell, robot, (&object, scale, support), out, spawn)?,
        Command::Plan {
            object,
            scale,
            from,
            to,
            support,
            arm,
            no_motion,
            json,
            waypoints,
            alternatives,
        } => {
            let command = PlanCommand {
                object: &object,
                scale,
                from: &from,
                to: &to,
                support,
                arm: arm.as_deref(),
                motion: !no_motion,
                json,
                waypoints,
                alternatives,
            };
            return plan(&cell, robot, &command);
        }
        Command::Fk { joints } => cli::forward(&robot, &joints)?,
        Command::Ik { pose, seed } => cli::inverse(&robot, &PoseCommand { pose, seed })?,
        Command::Placements {
            object,
            scale,
            support,
            pin_length,
            mu,
            physics,
            json,
        } => cli::placements(
            &cell.config,
            &PlacementsCommand {
                object: &object,
                scale,
                support,
                pin_length_m: pin_length,
                mu,
                physics,
                json,
            },
        )?,
        Command::Grasps {
            object,
            scale,
            density,
            json,
        } => cli::grasps(&cell.config, &object, scale, density, json)?,
        Command::Experiment(experiment) => run_experiment(&cell, robot, experiment)?,
        Command::ExportMesh { object, scale, out } => {
            cli::export_mesh(&cell.config, &object, scale, &out)?
        }
    };
    println!("{output}");
    Ok(ExitCode::SUCCESS)
}

/// `planner serve`: the planner's service on root `root` until SIGINT/SIGTERM.
fn serve(
    cell: &Cell,
    robot: &cell_robot::RobotModel,
    root: &str,
    log: &LogOverrides,
) -> anyhow::Result<ExitCode> {
    // Before anything of ours exists (the recording file included): one planner per root.
    let names = cell_ipc::ServiceNames::new(root);
    cell_ipc::services::claim_root(&names, &["planner"])?;
    let settings =
        LogSettings::resolve(&cell.config.logging, log, "planner").map_err(anyhow::Error::msg)?;
    let mut log = PlanLog::open(&settings)?;
    let node = cell_ipc::services::create_node(&names.node("planner"))?;
    cell_planner::service::serve(&cell.config, robot, &names, &node, &mut log)?;
    Ok(ExitCode::SUCCESS)
}

/// `planner inspect`: an object's placements, grasps and graph into a recording at `out`,
/// or a spawned viewer.
fn inspect(
    cell: &Cell,
    robot: cell_robot::RobotModel,
    (object, scale, support): (&str, Option<f64>, SupportModeArg),
    out: PathBuf,
    spawn: bool,
) -> anyhow::Result<String> {
    let mut settings =
        LogSettings::resolve(&cell.config.logging, &LogOverrides::default(), "inspect")
            .map_err(anyhow::Error::msg)?;
    settings.sink = if spawn {
        LogSink::Spawn
    } else {
        LogSink::File(out)
    };
    let mut log = PlanLog::open(&settings)?;
    if !log.is_enabled() {
        anyhow::bail!("planner inspect needs the `rerun` feature (this build has none)");
    }
    cli::inspect(&cell.config, robot, object, scale, support, &mut log)
}

/// `planner plan`: prints the plan; exits 2 when none was found.
fn plan(
    cell: &Cell,
    robot: cell_robot::RobotModel,
    command: &PlanCommand,
) -> anyhow::Result<ExitCode> {
    let (text, planned) = cli::plan(&cell.config, robot, command)?;
    println!("{text}");
    Ok(if planned {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

/// `planner experiment` (or `experiment merge`).
fn run_experiment(
    cell: &Cell,
    robot: cell_robot::RobotModel,
    e: ExperimentArgs,
) -> anyhow::Result<String> {
    if let Some(ExperimentAction::Merge {
        dirs,
        out,
        no_plots,
    }) = e.action
    {
        return cli::merge_experiment(&dirs, &out, !no_plots);
    }
    cli::run_experiment(
        &cell.config,
        robot,
        &cli::ExperimentCommand {
            objects: &e.objects,
            supports: &e.supports,
            trials: e.trials,
            seed: e.seed,
            stride: e.stride,
            sweep: e.sweep,
            values: e.values.as_deref(),
            out: &e.out,
            jobs: e.jobs,
            plots: !e.no_plots,
            progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            shard: e.shard,
        },
    )
}
