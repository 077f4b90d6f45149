//! `cell`: the operator's command for the regrasp cell.

use std::path::PathBuf;
use std::process::ExitCode;

use cell_controller::{cli, launcher};
use cell_ipc::{CommandKind, ExecutorCommand};
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "cell",
    version,
    about = "Regrasp cell controller: IRB140 + Robotiq 2F-85 + support pin"
)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Start the executors and the planner, run the tasks, print a summary; exit 1 if a
    /// task failed.
    Run {
        /// Cell file; the embedded default cell when omitted.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Task list (TOML, [[task]] entries); the embedded default tasks when omitted.
        #[arg(long, conflicts_with = "arms_only")]
        tasks: Option<PathBuf>,
        /// On the arms' host of a split cell: run only the executors of the cell file's
        /// `bridge.remote_arms` and the bridge the planner's host reaches them through,
        /// until Ctrl-C.
        #[arg(long)]
        arms_only: bool,
        /// After the tasks (none with an empty task file), stay up until Ctrl-C or SIGTERM:
        /// a cell that ROS 2 drives ([ros] in the cell file).
        #[arg(long, conflicts_with = "arms_only")]
        serve: bool,
        /// Service name root.
        #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
        root: String,
        /// Give up on a task whose plan runs this many seconds, or on a task still waiting
        /// for its plan when no task has had news for as long.
        #[arg(long, default_value_t = 300)]
        task_timeout_s: u64,
        /// Start the rerun viewer and stream the run to it.
        #[arg(long, conflicts_with_all = ["connect", "rrd", "no_log"])]
        spawn: bool,
        /// Stream the run to a running rerun viewer at URL
        /// (e.g. rerun+http://127.0.0.1:9876/proxy).
        #[arg(long, value_name = "URL", conflicts_with_all = ["rrd", "no_log"])]
        connect: Option<String>,
        /// Write the recording to this .rrd file (default from the cell file: out/cell.rrd).
        #[arg(long, value_name = "FILE.rrd", conflicts_with = "no_log")]
        rrd: Option<PathBuf>,
        /// Log nothing.
        #[arg(long)]
        no_log: bool,
    },
    /// Run random tasks on the supervised cell for MINUTES while killing (SIGKILL) and
    /// freezing (SIGSTOP/SIGCONT) its children at random; report what became of every
    /// task, the restarts, the time back to service, memory and shared-memory leftovers;
    /// exit 1 if a task hung, memory grew past the bound or anything was left behind.
    Soak {
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
        root: String,
        /// How long to start tasks and do chaos (minutes).
        #[arg(long, default_value_t = 30.0)]
        minutes: f64,
        /// Seed of the random tasks and chaos (default: from the clock, printed).
        #[arg(long)]
        seed: Option<u64>,
        /// Shortest and longest pause between chaos events (s).
        #[arg(long, num_args = 2, value_names = ["MIN", "MAX"], default_values_t = [5.0, 20.0])]
        chaos_interval_s: Vec<f64>,
        /// A task with no result for this long counts as hung.
        #[arg(long, default_value_t = 120)]
        task_timeout_s: u64,
    },
    /// Print the live state of each arm of a running cell.
    Status {
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
        root: String,
    },
    /// Stop ARM on its path: the running plan ends (`stopped`), the queue is dropped.
    Stop(OperatorArgs),
    /// Hold ARM on its path; `cell resume ARM` goes on where it stopped.
    Hold(OperatorArgs),
    /// Resume a held ARM.
    Resume(OperatorArgs),
    /// Reset a faulted ARM (a Robotiq gripper is activated anew).
    Reset(OperatorArgs),
    /// Set ARM's speed override to PERCENT (0 … 100) of the planned speed: the trajectory
    /// clock ramps to it within every joint's acceleration limit; 0 holds on the path.
    Speed {
        #[command(flatten)]
        arm: OperatorArgs,
        /// Percent of the planned speed, 0 … 100.
        percent: f64,
    },
    /// Cancel TASK of the running cell: a queued task is dropped, a running one stops its
    /// arm on its path (the next task runs).
    Cancel {
        /// The task, as the task list names it.
        task: String,
        #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
        root: String,
    },
    /// Hand the tasks of TASKS.toml to the running cell (`cell run --serve`): they join
    /// its queue; follow them to their end and print a summary; exit 1 if one failed.
    /// Ctrl-C gives up those not yet ended.
    Submit {
        /// Task list (TOML, [[task]] entries, as `cell run --tasks` takes).
        tasks: PathBuf,
        #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
        root: String,
    },
    /// Cell configuration files.
    Config {
        #[command(subcommand)]
        command: ConfigCommand,
    },
    /// The certificates of a split cell's hosts (mutual TLS between their bridges).
    Certs {
        #[command(subcommand)]
        command: CertsCommand,
    },
}

#[derive(Subcommand)]
enum CertsCommand {
    /// Make the cell's CA and one certificate per host role in DIR: ca.pem and ca.key (keep
    /// it off the hosts), planner.pem/.key, arms.pem/.key; names from the cell file.
    Init {
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
        root: String,
        /// How long the host certificates are valid (days).
        #[arg(long, default_value_t = cell_certs::HOST_DAYS)]
        days: u32,
    },
    /// Print each certificate's subject, names, issuer, validity, days left, fingerprint.
    Show {
        #[arg(long)]
        config: Option<PathBuf>,
        /// The folder (default: the cell file's bridge.security.certs).
        #[arg(long, value_name = "DIR")]
        certs: Option<PathBuf>,
    },
    /// A new key and certificate for ROLE (planner or arms) under the same CA.
    Renew {
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long, value_name = "DIR")]
        certs: Option<PathBuf>,
        #[arg(long)]
        role: String,
        #[arg(long, default_value_t = cell_certs::HOST_DAYS)]
        days: u32,
        /// The CA key (default: ca.key in the folder).
        #[arg(long, value_name = "FILE")]
        ca_key: Option<PathBuf>,
        #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
        root: String,
    },
    /// A new CA beside the old one (ca.pem trusts both) and new certificates for both hosts.
    Rollover {
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long, value_name = "DIR")]
        certs: Option<PathBuf>,
        #[arg(long, default_value_t = cell_certs::HOST_DAYS)]
        days: u32,
        #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
        root: String,
    },
}

/// Which arm of which running cell.
#[derive(clap::Args)]
struct OperatorArgs {
    /// The arm, as the cell file names it.
    arm: String,
    #[arg(long)]
    config: Option<PathBuf>,
    #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
    root: String,
}

#[derive(Subcommand)]
enum ConfigCommand {
    /// Validate a cell file (the embedded default when FILE is omitted); exit 1 if invalid.
    Check { file: Option<PathBuf> },
    /// Print the embedded default cell file, a starting point for your own.
    Default,
}

fn main() -> ExitCode {
    let result = match Args::parse().command {
        Command::Run {
            config,
            tasks,
            root,
            task_timeout_s,
            spawn,
            connect,
            rrd,
            no_log,
            arms_only,
            serve,
        } => {
            let sink = if no_log {
                Some("none")
            } else if spawn {
                Some("spawn")
            } else if connect.is_some() {
                Some("connect")
            } else {
                None
            };
            let options = launcher::RunOptions {
                config,
                tasks,
                root,
                task_timeout: std::time::Duration::from_secs(task_timeout_s),
                log: cell_recording::LogOverrides {
                    sink: sink.map(str::to_string),
                    file: rrd,
                    url: connect,
                    recording_id: None,
                },
                progress: true,
                arms_only,
                serve,
            };
            return report(launcher::run(&options).map(|report| {
                let ok = report.tasks.iter().all(|r| r.success);
                let text = if arms_only {
                    std::iter::once("cell: the remote arms are stopped".to_string())
                        .chain(report.logging.iter().cloned())
                        .collect::<Vec<_>>()
                        .join("\n")
                } else {
                    launcher::summary(&report)
                };
                (text, ok)
            }));
        }
        Command::Soak {
            config,
            root,
            minutes,
            seed,
            chaos_interval_s,
            task_timeout_s,
        } => {
            return soak(
                config,
                root,
                minutes,
                seed,
                &chaos_interval_s,
                task_timeout_s,
            );
        }
        Command::Status { config, root } => cli::status::status(config.as_deref(), &root),
        Command::Stop(a) => operator(a, ExecutorCommand::new(0, CommandKind::Stop)),
        Command::Hold(a) => operator(a, ExecutorCommand::new(0, CommandKind::Hold)),
        Command::Resume(a) => operator(a, ExecutorCommand::new(0, CommandKind::Resume)),
        Command::Reset(a) => operator(a, ExecutorCommand::new(0, CommandKind::Reset)),
        Command::Speed { arm, percent } => speed(arm, percent),
        Command::Cancel { task, root } => cli::operator::cancel(&root, &task),
        Command::Submit { tasks, root } => {
            return report(cli::submit::submit(&root, &tasks));
        }
        Command::Config {
            command: ConfigCommand::Check { file },
        } => cli::config::check(file.as_deref()),
        Command::Config {
            command: ConfigCommand::Default,
        } => Ok(cli::config::default_text().trim_end().to_string()),
        Command::Certs { command } => certs(command),
    };
    match result {
        Ok(text) => {
            println!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("cell: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn certs(command: CertsCommand) -> anyhow::Result<String> {
    use cli::certs;
    match command {
        CertsCommand::Init {
            config,
            out,
            root,
            days,
        } => certs::init(config.as_deref(), &root, &out, days),
        CertsCommand::Show { config, certs } => certs::show(config.as_deref(), certs.as_deref()),
        CertsCommand::Renew {
            config,
            certs,
            role,
            days,
            ca_key,
            root,
        } => certs::renew(
            config.as_deref(),
            &root,
            certs.as_deref(),
            &role,
            days,
            ca_key.as_deref(),
        ),
        CertsCommand::Rollover {
            config,
            certs,
            days,
            root,
        } => certs::rollover(config.as_deref(), &root, certs.as_deref(), days),
    }
}

fn speed(arm: OperatorArgs, percent: f64) -> anyhow::Result<String> {
    if (0.0..=100.0).contains(&percent) {
        operator(arm, ExecutorCommand::speed(0, percent / 100.0))
    } else {
        Err(anyhow::anyhow!(
            "PERCENT must be a number from 0 to 100 (got {percent}); e.g. `cell speed {} 30`",
            arm.arm
        ))
    }
}

fn operator(args: OperatorArgs, command: ExecutorCommand) -> anyhow::Result<String> {
    cli::operator::command(args.config.as_deref(), &args.root, &args.arm, command)
}

fn soak(
    config: Option<PathBuf>,
    root: String,
    minutes: f64,
    seed: Option<u64>,
    chaos_interval_s: &[f64],
    task_timeout_s: u64,
) -> ExitCode {
    let (low, high) = (chaos_interval_s[0], chaos_interval_s[1]);
    if !(minutes > 0.0 && minutes <= 24.0 * 60.0) {
        eprintln!("cell: error: --minutes {minutes} is out of range: give 0 < MINUTES ≤ 1440");
        return ExitCode::FAILURE;
    }
    if !(low >= 0.5 && high >= low && high <= 3600.0) {
        eprintln!(
            "cell: error: --chaos-interval-s {low} {high}: give 0.5 ≤ MIN ≤ MAX ≤ 3600 seconds"
        );
        return ExitCode::FAILURE;
    }
    let seed = seed.unwrap_or_else(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64)
    });
    let options = launcher::soak::SoakOptions {
        run: launcher::RunOptions {
            config,
            tasks: None,
            root,
            task_timeout: std::time::Duration::from_secs(task_timeout_s),
            log: cell_recording::LogOverrides {
                sink: Some("none".to_string()),
                ..Default::default()
            },
            progress: false,
            arms_only: false,
            serve: false,
        },
        duration: std::time::Duration::from_secs_f64(minutes * 60.0),
        seed,
        chaos_interval_s: (low, high),
    };
    eprintln!("cell: soak for {minutes} min with seed {seed}");
    report(launcher::soak::soak(&options).map(|r| (r.text(), r.verdict().is_empty())))
}

/// Prints a run's report; exit 0 when it passed, 1 when it did not or could not run.
fn report(outcome: anyhow::Result<(String, bool)>) -> ExitCode {
    match outcome {
        Ok((text, passed)) => {
            println!("{text}");
            if passed {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }
        Err(e) => {
            eprintln!("cell: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
