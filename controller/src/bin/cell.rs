//! `cell`: the operator's command for the regrasp cell.

use std::path::PathBuf;
use std::process::ExitCode;

use cell_controller::cli;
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
