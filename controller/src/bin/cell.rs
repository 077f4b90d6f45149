//! `cell`: the operator's command for the regrasp cell.

use std::path::PathBuf;
use std::process::ExitCode;

use cell_controller::{cli, launcher};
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
        #[arg(long)]
        tasks: Option<PathBuf>,
        /// Service name root.
        #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
        root: String,
        /// Give up on a task after this many seconds.
        #[arg(long, default_value_t = 300)]
        task_timeout_s: u64,
    },
    /// Print the live state of each arm of a running cell.
    Status {
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
        root: String,
    },
    /// Cell configuration files.
    Config {
        #[command(subcommand)]
        command: ConfigCommand,
    },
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
        } => {
            let options = launcher::RunOptions {
                config,
                tasks,
                root,
                task_timeout: std::time::Duration::from_secs(task_timeout_s),
            };
            return match launcher::run(&options) {
                Ok(results) => {
                    println!("{}", launcher::summary(&results));
                    if results.iter().all(|r| r.success) {
                        ExitCode::SUCCESS
                    } else {
                        ExitCode::FAILURE
                    }
                }
                Err(e) => {
                    eprintln!("cell: error: {e:#}");
                    ExitCode::FAILURE
                }
            };
        }
        Command::Status { config, root } => cli::status::status(config.as_deref(), &root),
        Command::Config {
            command: ConfigCommand::Check { file },
        } => cli::config::check(file.as_deref()),
        Command::Config {
            command: ConfigCommand::Default,
        } => Ok(cli::config::default_text().trim_end().to_string()),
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
