//! `cell-bridge`: one per host, it carries a cell's services for the arms on other hosts
//! between local iceoryx2 and Zenoh.
//!
//! On the planner's host ([`Side::Planner`]) it serves each remote arm's trajectory and
//! command services and publishes its state and link state, as if the arm's executor were
//! local; on the arms' host ([`Side::Arms`]) it is a client of the local executors and
//! publishes their state. Between the two: Zenoh (peer to peer over TCP), every message
//! a `cell_ipc::wire` frame in an envelope ([`frame`]) that says which request it answers
//! and which link generation it belongs to ([`link`]). Every message is validated on
//! receipt exactly as a local receiver validates it, and the executor checks every
//! bridged segment as it checks a local one.
//!
//! A lost link (nothing heard for `bridge.link_timeout_s`): on the planner's host the
//! bridge answers every open and every new request with `link_lost`, stops publishing the
//! arm's state and says `up = 0` on `<root>/<arm>/link`, so the planner ends the task with
//! `link_lost`; on the arm's host it stops the arm on its path (the executor's controlled
//! stop) and holds. When the link is back the planner resets the held arm and the next
//! task runs.
//!
//! Who may use the link ([`security`]): with `bridge.security.mode = "mtls"` each host
//! shows its role's certificate of the cell's CA and may send only what its role sends;
//! refused connections and unexpected peers are counted ([`refusals`]). Every frame is
//! checked against the link's generation and against replays ([`replay`]).

mod arm_side;
pub mod frame;
pub mod link;
mod options;
mod planner_side;
pub mod refusals;
pub mod replay;
pub mod security;
mod transport;

use std::time::{Duration, Instant};

use anyhow::Context;
use cell_ipc::ServiceNames;
use cell_ipc::services::create_node;
use zenoh::Wait;

pub use options::{Options, Side};
use refusals::{PeerWatch, Refusals};
use security::Security;
pub use transport::{Counters, HEARTBEAT_PERIOD, open_session};
use transport::{Keys, Step, zenoh_error};

/// The loop's sleep between looks at both sides while messages flow (it also wakes on
/// SIGINT/SIGTERM): an executor's state is there to be polled, not announced.
const POLL: Duration = Duration::from_micros(200);
/// The sleep when no message has passed for [`IDLE_AFTER`]: an idle bridge costs about a
/// tenth of the CPU of a busy one, and the first message after a pause waits this long
/// at most.
const IDLE_POLL: Duration = Duration::from_millis(2);
const IDLE_AFTER: Duration = Duration::from_millis(200);
/// Runs the bridge until SIGINT/SIGTERM (or its launcher's death).
pub fn run(options: &Options) -> anyhow::Result<()> {
    let names = ServiceNames::new(&options.root);
    let node = create_node(&names.node(&format!("bridge-{}", options.side.name())))?;
    let mut refusals = Refusals::default();
    refusals::install(&refusals);
    let (session, mut peers) = secured_session(options)?;
    // The start time: a restarted bridge's session is higher (see `replay`).
    let session_id = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(1, |d| d.as_nanos() as u64);
    let mut counters = Counters::default();
    let mut arms: Vec<Box<dyn Step>> = Vec::new();
    for arm in &options.arms {
        let keys = Keys::new(&options.root, arm);
        arms.push(match options.side {
            Side::Planner => Box::new(
                planner_side::RemoteArm::new(
                    &node, &names, &session, arm, keys, options, session_id,
                )
                .with_context(|| format!("bridging arm `{arm}`"))?,
            ),
            Side::Arms => Box::new(
                arm_side::LocalArm::new(&node, &names, &session, arm, keys, options, session_id)
                    .with_context(|| format!("bridging arm `{arm}`"))?,
            ),
        });
    }
    eprintln!(
        "bridge: serving arms {:?} on `{}` ({} side; listen {:?}, connect {:?}, link timeout {:.2} s, {})",
        options.arms,
        options.root,
        options.side.name(),
        options.listen,
        options.connect,
        options.link_timeout.as_secs_f64(),
        match &options.security {
            Security::None => "NO authentication".to_string(),
            Security::Mtls { certs, .. } => format!(
                "mutual TLS with {}, peer `{}` only",
                certs.display(),
                options
                    .security
                    .peer_name(&options.root)
                    .unwrap_or_default()
            ),
        }
    );
    let launcher = cell_ipc::supervision::LauncherWatch::from_env();
    let mut last_beat = Instant::now() - HEARTBEAT_PERIOD;
    let (mut messages, mut last_message) = (0, Instant::now());
    loop {
        if counters.messages() != messages {
            messages = counters.messages();
            last_message = Instant::now();
        }
        let idle = last_message.elapsed() > IDLE_AFTER;
        if node.wait(if idle { IDLE_POLL } else { POLL }).is_err() {
            break;
        }
        if let Some(watch) = launcher.filter(|w| w.launcher_gone()) {
            eprintln!(
                "bridge: the launcher (pid {}) is gone; stopping",
                watch.pid()
            );
            break;
        }
        let now = Instant::now();
        let beat = now.duration_since(last_beat) >= HEARTBEAT_PERIOD;
        if beat {
            last_beat = now;
        }
        refusals.report(now);
        counters.refused = refusals.counts();
        if let Some(peers) = &mut peers {
            peers.look();
            counters.unexpected_peers = peers.unexpected;
        }
        for arm in &mut arms {
            arm.step(now, beat, &mut counters)?;
        }
    }
    say_stopped(&counters);
    drop(arms);
    session
        .close()
        .wait()
        .map_err(zenoh_error("close the Zenoh session"))
}

/// The Zenoh session `options` asks for, and with mutual TLS the watch on its peers' names.
fn secured_session(options: &Options) -> anyhow::Result<(zenoh::Session, Option<PeerWatch>)> {
    let settings = match &options.security {
        Security::None => {
            say_unsecured(options);
            Vec::new()
        }
        Security::Mtls { certs, role } => {
            security::mtls_settings(certs, *role, &options.root, &options.arms)
        }
    };
    let session = open_session(&options.listen, &options.connect, &settings)?;
    let peers = match options.security.peer_name(&options.root) {
        Some(name) => Some(PeerWatch::new(&session, name)?),
        None => None,
    };
    Ok((session, peers))
}

/// The bridge's stop line: what it carried and what it refused.
fn say_stopped(counters: &Counters) {
    eprintln!(
        "bridge: stopped; {} messages sent, {} received, {} malformed, {} stale, {} out of range, {} replayed, {} send failures; {} connections refused, {} unexpected peers",
        counters.sent,
        counters.received,
        counters.malformed,
        counters.stale,
        counters.out_of_range,
        counters.replayed,
        counters.send_failures,
        cell_ipc::refusal_summary(&counters.refused),
        counters.unexpected_peers
    );
}

/// The warning every start of an unsecured bridge gives.
fn say_unsecured(options: &Options) {
    let reach: Vec<&String> = options.listen.iter().chain(&options.connect).collect();
    eprintln!(
        "bridge: WARNING: bridge.security.mode = \"none\": no certificate and no access control on {reach:?}. Anyone who reaches that port can stop, resume, reset and re-speed the arms {:?}, send them trajectory segments that pass the executor's limits, open their grippers mid-carry, and read their state. Use mode = \"mtls\" with `cell certs init`.",
        options.arms
    );
}
