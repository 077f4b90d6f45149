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
mod planner_side;

use std::time::{Duration, Instant};

use anyhow::Context;
use cell_ipc::ServiceNames;
use cell_ipc::services::create_node;
use zenoh::Wait;

/// Which host this bridge runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The planner's host: the remote arms' services are served here.
    Planner,
    /// The arms' host: the local executors are reached from here.
    Arms,
}

impl Side {
    pub fn name(self) -> &'static str {
        match self {
            Side::Planner => "planner",
            Side::Arms => "arms",
        }
    }
}

/// What one bridge process does.
#[derive(Debug, Clone)]
pub struct Options {
    pub side: Side,
    pub root: String,
    /// The remote arms this bridge carries.
    pub arms: Vec<String>,
    /// Zenoh endpoints to listen on and to connect to.
    pub listen: Vec<String>,
    pub connect: Vec<String>,
    pub link_timeout: Duration,
}

/// How often each end says it is there.
pub const HEARTBEAT_PERIOD: Duration = Duration::from_millis(50);
/// How often the planner's side publishes a `LinkState`.
const LINK_STATE_PERIOD: Duration = Duration::from_millis(20);
/// The loop's sleep between looks at both sides while messages flow (it also wakes on
/// SIGINT/SIGTERM): an executor's state is there to be polled, not announced.
const POLL: Duration = Duration::from_micros(200);
/// The sleep when no message has passed for [`IDLE_AFTER`]: an idle bridge costs about a
/// tenth of the CPU of a busy one, and the first message after a pause waits this long
/// at most.
const IDLE_POLL: Duration = Duration::from_millis(2);
const IDLE_AFTER: Duration = Duration::from_millis(200);
/// Zenoh's own transport lease: a TCP connection silent this long is closed, dropping what
/// it still buffered, and reconnected when the network is back.
const TRANSPORT_LEASE_MS: u32 = 1000;

/// The Zenoh keys of one arm's link.
pub(crate) struct Keys {
    pub segment: String,
    pub segment_ack: String,
    pub command: String,
    pub command_ack: String,
    pub state: String,
    pub beat_planner: String,
    pub beat_arms: String,
}

impl Keys {
    fn new(root: &str, arm: &str) -> Self {
        let key = |what: &str| format!("{root}/{arm}/bridge/{what}");
        Self {
            segment: key("segment"),
            segment_ack: key("segment_ack"),
            command: key("command"),
            command_ack: key("command_ack"),
            state: key("state"),
            beat_planner: key("heartbeat/planner"),
            beat_arms: key("heartbeat/arms"),
        }
    }
}

pub(crate) type Sub =
    zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>;
pub(crate) type Pub = zenoh::pubsub::Publisher<'static>;

fn zenoh_error(what: &str) -> impl Fn(zenoh::Error) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("cannot {what}: {e}")
}

/// A Zenoh peer session with multicast scouting off and exactly these endpoints.
pub fn open_session(listen: &[String], connect: &[String]) -> anyhow::Result<zenoh::Session> {
    let mut config = zenoh::Config::default();
    let list = |endpoints: &[String]| {
        let quoted: Vec<String> = endpoints.iter().map(|e| format!("\"{e}\"")).collect();
        format!("[{}]", quoted.join(","))
    };
    let settings = [
        ("mode", "\"peer\"".to_string()),
        ("scouting/multicast/enabled", "false".to_string()),
        ("listen/endpoints", list(listen)),
        ("connect/endpoints", list(connect)),
        ("transport/link/tx/lease", TRANSPORT_LEASE_MS.to_string()),
        ("transport/link/tx/keep_alive", "4".to_string()),
    ];
    for (key, value) in settings {
        config
            .insert_json5(key, &value)
            .map_err(|e| anyhow::anyhow!("cannot set Zenoh {key} = {value}: {e}"))?;
    }
    zenoh::open(config).wait().map_err(|e| {
        anyhow::anyhow!(
            "cannot open the Zenoh session (listen {}, connect {}): {e}; is another bridge listening on that port?",
            list(listen),
            list(connect)
        )
    })
}

pub(crate) fn publisher(session: &zenoh::Session, key: &str) -> anyhow::Result<Pub> {
    session
        .declare_publisher(key.to_string())
        .express(true)
        .wait()
        .map_err(zenoh_error(&format!("declare the Zenoh publisher {key}")))
}

pub(crate) fn subscriber(session: &zenoh::Session, key: &str) -> anyhow::Result<Sub> {
    session
        .declare_subscriber(key.to_string())
        .wait()
        .map_err(zenoh_error(&format!("declare the Zenoh subscriber {key}")))
}

/// The next envelope's bytes from `sub`, if any.
pub(crate) fn next_bytes(sub: &Sub) -> Option<Vec<u8>> {
    match sub.try_recv() {
        Ok(Some(sample)) => Some(sample.payload().to_bytes().into_owned()),
        _ => None,
    }
}

/// What a bridge counted, printed when it stops.
#[derive(Debug, Default, Clone, Copy)]
pub struct Counters {
    /// Messages carried to the other host and from it.
    pub sent: u64,
    pub received: u64,
    /// Envelopes or frames that did not decode or validate.
    pub malformed: u64,
    /// Frames of an older link generation, dropped.
    pub stale: u64,
    /// Zenoh refused to send.
    pub send_failures: u64,
}

impl Counters {
    /// Sends a message's envelope.
    pub(crate) fn put(&mut self, publisher: &Pub, bytes: &[u8]) {
        match publisher.put(bytes.to_vec()).wait() {
            Ok(()) => self.sent += 1,
            Err(_) => self.send_failures += 1,
        }
    }

    /// Sends a heartbeat (not counted as a message).
    pub(crate) fn beat(&mut self, publisher: &Pub, bytes: &[u8]) {
        if publisher.put(bytes.to_vec()).wait().is_err() {
            self.send_failures += 1;
        }
    }

    /// Messages carried either way so far.
    fn messages(&self) -> u64 {
        self.sent + self.received
    }
}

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

/// One arm's side of a bridge, given a turn of the loop.
pub(crate) trait Step {
    /// Takes what arrived on both sides and forwards it; with `beat`, also sends a
    /// heartbeat of that session id.
    fn step(
        &mut self,
        now: Instant,
        beat: Option<u64>,
        counters: &mut Counters,
    ) -> anyhow::Result<()>;
}

/// What a frame heard at `generation` means, and what to print about the link.
pub(crate) fn hear(
    link: &mut link::Link,
    arm: &str,
    generation: u64,
    session: Option<u64>,
    now: Instant,
    counters: &mut Counters,
) -> link::Heard {
    let was_up = link.is_up();
    let restarted = session.is_some_and(|s| link.peer_session().is_some_and(|p| p != s));
    let heard = link.heard(generation, session, now);
    if matches!(heard, link::Heard::Stale | link::Heard::LostStale) {
        counters.stale += 1;
    }
    if restarted {
        eprintln!(
            "bridge: {arm}: the other host's bridge restarted; what was in flight to it is ended"
        );
    } else if heard == link::Heard::LostThenCurrent {
        eprintln!(
            "bridge: {arm}: the other host saw the link lost (generation {}); what was in flight is ended",
            link.generation()
        );
    }
    if !was_up && link.is_up() {
        eprintln!("bridge: {arm}: link up (generation {})", link.generation());
    }
    heard
}

/// One message envelope from `bytes`: its correlation id and wire frame when it counts,
/// and whether hearing it ended the link as it was (the caller ends what was in flight).
pub(crate) fn hear_message<'a>(
    link: &mut link::Link,
    arm: &str,
    bytes: &'a [u8],
    now: Instant,
    counters: &mut Counters,
) -> (Option<(u64, &'a [u8])>, bool) {
    match frame::open(bytes) {
        Ok(frame::Envelope::Message {
            generation,
            correlation,
            frame,
        }) => match hear(link, arm, generation, None, now, counters) {
            link::Heard::Current => (Some((correlation, frame)), false),
            link::Heard::LostThenCurrent => (Some((correlation, frame)), true),
            link::Heard::Stale => (None, false),
            link::Heard::LostStale => (None, true),
        },
        _ => {
            counters.malformed += 1;
            (None, false)
        }
    }
}

/// Takes every heartbeat waiting on `beats`; true when one ended the link as it was.
pub(crate) fn hear_beats(
    beats: &Sub,
    link: &mut link::Link,
    arm: &str,
    now: Instant,
    counters: &mut Counters,
) -> bool {
    let mut lost = false;
    while let Some(bytes) = next_bytes(beats) {
        match frame::open(&bytes) {
            Ok(frame::Envelope::Heartbeat {
                generation,
                session,
            }) => {
                let heard = hear(link, arm, generation, Some(session), now, counters);
                lost |= matches!(heard, link::Heard::LostThenCurrent | link::Heard::LostStale);
            }
            _ => counters.malformed += 1,
        }
    }
    lost
}

/// A lost link, said once.
pub(crate) fn say_lost(arm: &str, link: &link::Link, timeout: Duration) {
    eprintln!(
        "bridge: {arm}: link lost: nothing heard for {:.2} s (now generation {})",
        timeout.as_secs_f64(),
        link.generation()
    );
}
