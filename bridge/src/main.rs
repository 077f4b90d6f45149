//! `cell-bridge`: carries a cell's services for its remote arms between this host's
//! iceoryx2 and Zenoh. `cell run` starts one on each host of a split cell; see the README.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::bail;
use cell_bridge::security::Security;
use cell_bridge::{Options, Side};
use cell_config::Cell;
use clap::{Parser, ValueEnum};

#[derive(Clone, Copy, ValueEnum)]
enum SideArg {
    /// The planner's host: serve the remote arms' services here.
    Planner,
    /// The arms' host: reach the local executors of the remote arms.
    Arms,
}

#[derive(Parser)]
#[command(
    name = "cell-bridge",
    version,
    about = "Carries a regrasp cell's services between hosts over Zenoh"
)]
struct Args {
    /// Which host this is.
    #[arg(long, value_enum)]
    side: SideArg,
    /// Cell file; the embedded default cell when omitted. Its [bridge] section names the
    /// remote arms and the endpoints.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Service name root.
    #[arg(long, default_value = cell_ipc::services::DEFAULT_ROOT)]
    root: String,
    /// Carry only these remote arms (default: all of bridge.remote_arms).
    #[arg(long = "arm", value_name = "NAME")]
    arms: Vec<String>,
    /// Listen on these Zenoh endpoints instead of the cell file's.
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// Connect to these Zenoh endpoints instead of the cell file's.
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
}

fn options(args: Args) -> anyhow::Result<Options> {
    let cell = Cell::load(args.config.as_deref())?;
    let bridge = &cell.config.bridge;
    if bridge.remote_arms.is_empty() {
        bail!(
            "the cell file names no remote arms: list them in [bridge] remote_arms (see `cell config default`)"
        );
    }
    for arm in &args.arms {
        if !bridge.remote_arms.contains(arm) {
            bail!(
                "--arm {arm}: not a remote arm of the cell; bridge.remote_arms = {:?}",
                bridge.remote_arms
            );
        }
    }
    let side = match args.side {
        SideArg::Planner => Side::Planner,
        SideArg::Arms => Side::Arms,
    };
    let endpoints = match side {
        Side::Planner => &bridge.planner_host,
        Side::Arms => &bridge.arm_host,
    };
    let or_file = |given: Vec<String>, file: &Vec<String>| {
        if given.is_empty() {
            file.clone()
        } else {
            given
        }
    };
    let listen = or_file(args.listen, &endpoints.listen);
    let connect = or_file(args.connect, &endpoints.connect);
    if listen.is_empty() && connect.is_empty() {
        bail!(
            "the {} host's bridge has no endpoint: give bridge.{}.listen or .connect in the cell file, or --listen/--connect",
            side.name(),
            if side == Side::Planner {
                "planner_host"
            } else {
                "arm_host"
            }
        );
    }
    let security = if bridge.security.is_mtls() {
        let certs = cell_certs::certs_dir(&cell);
        let role = side.role();
        let own =
            cell_certs::read::check_own(&certs, role, &args.root, cell_certs::read::now_unix())?;
        for warning in &own.warnings {
            eprintln!("bridge: warning: {warning}");
        }
        Security::Mtls { certs, role }
    } else {
        Security::None
    };
    Ok(Options {
        side,
        root: args.root,
        arms: if args.arms.is_empty() {
            bridge.remote_arms.clone()
        } else {
            args.arms
        },
        listen,
        connect,
        link_timeout: Duration::from_secs_f64(bridge.link_timeout_s),
        security,
    })
}

fn main() -> ExitCode {
    match options(Args::parse()).and_then(|o| cell_bridge::run(&o)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cell-bridge: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
