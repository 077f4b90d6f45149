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

mod arm_side;
pub mod frame;
pub mod link;
mod options;
mod planner_side;
mod transport;

use std::time::{Duration, Instant};

use anyhow::Context;
use cell_ipc::ServiceNames;
use cell_ipc::services::create_node;
use zenoh::Wait;

pub use options::{Options, Side};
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
    let session = open_session(&options.listen, &options.connect)?;
    let session_id = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
        ^ u64::from(std::process::id()) << 32;
    let mut counters = Counters::default();
    let mut arms: Vec<Box<dyn Step>> = Vec::new();
    for arm in &options.arms {
        let keys = Keys::new(&options.root, arm);
        arms.push(match options.side {
            Side::Planner => Box::new(
                planner_side::RemoteArm::new(&node, &names, &session, arm, keys, options)
                    .with_context(|| format!("bridging arm `{arm}`"))?,
            ),
            Side::Arms => Box::new(
                arm_side::LocalArm::new(&node, &names, &session, arm, keys, options)
                    .with_context(|| format!("bridging arm `{arm}`"))?,
            ),
        });
    }
    eprintln!(
        "bridge: serving arms {:?} on `{}` ({} side; listen {:?}, connect {:?}, link timeout {:.2} s)",
        options.arms,
        options.root,
        options.side.name(),
        options.listen,
        options.connect,
        options.link_timeout.as_secs_f64()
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
        for arm in &mut arms {
            arm.step(now, beat.then_some(session_id), &mut counters)?;
        }
    }
    eprintln!(
        "bridge: stopped; {} messages sent, {} received, {} malformed, {} stale, {} send failures",
        counters.sent,
        counters.received,
        counters.malformed,
        counters.stale,
        counters.send_failures
    );
    drop(arms);
    session
        .close()
        .wait()
        .map_err(zenoh_error("close the Zenoh session"))
}
