//! What both sides of a bridge share: the Zenoh session and the keys of an arm's link,
//! the counters, hearing frames and heartbeats against the link's generation, and the
//! answers to what the other side cannot be given. [`crate::planner_side`] and
//! [`crate::arm_side`] are built on it; [`crate::run`] drives them.

use std::time::{Duration, Instant};

use cell_ipc::{CommandAck, ExecutorCommand, ExecutorMode, FixedText};
use zenoh::Wait;

use crate::replay::{Replay, Replayed};
use crate::{frame, link};
/// How often each end says it is there.
pub const HEARTBEAT_PERIOD: Duration = Duration::from_millis(50);
/// How often the planner's side publishes a `LinkState`.
pub(crate) const LINK_STATE_PERIOD: Duration = Duration::from_millis(20);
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
    pub(crate) fn new(root: &str, arm: &str) -> Self {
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

/// One key's subscriber and its record of the frames it took.
pub(crate) struct Inbox {
    sub: Sub,
    replay: Replay,
}

impl Inbox {
    pub(crate) fn new(
        session: &zenoh::Session,
        key: &str,
        timeout: Duration,
    ) -> anyhow::Result<Self> {
        Ok(Self {
            sub: subscriber(session, key)?,
            replay: Replay::new(timeout),
        })
    }

    /// The next envelope's bytes, if any.
    pub(crate) fn next(&self) -> Option<Vec<u8>> {
        next_bytes(&self.sub)
    }
}

pub(crate) fn zenoh_error(what: &str) -> impl Fn(zenoh::Error) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("cannot {what}: {e}")
}

/// A Zenoh peer session with multicast scouting off, exactly these endpoints, and the
/// settings of `security` (mutual TLS and its access control; see [`crate::security`]).
pub fn open_session(
    listen: &[String],
    connect: &[String],
    security: &[(String, serde_json::Value)],
) -> anyhow::Result<zenoh::Session> {
    let mut config = zenoh::Config::default();
    let list = |endpoints: &[String]| serde_json::json!(endpoints);
    let mut settings: Vec<(String, serde_json::Value)> = vec![
        ("mode".into(), "peer".into()),
        ("scouting/multicast/enabled".into(), false.into()),
        ("listen/endpoints".into(), list(listen)),
        ("connect/endpoints".into(), list(connect)),
        ("transport/link/tx/lease".into(), TRANSPORT_LEASE_MS.into()),
        ("transport/link/tx/keep_alive".into(), 4.into()),
    ];
    settings.extend(security.iter().cloned());
    for (key, value) in &settings {
        config
            .insert_json5(key, &value.to_string())
            .map_err(|e| anyhow::anyhow!("cannot set Zenoh {key} = {value}: {e}"))?;
    }
    zenoh::open(config).wait().map_err(|e| {
        anyhow::anyhow!(
            "cannot open the Zenoh session (listen {}, connect {}): {e}; is another bridge listening on that port, or a certificate file missing?",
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
    /// Frames of a generation no end can have counted to, refused.
    pub out_of_range: u64,
    /// Frames taken before, or of a session that is over, refused.
    pub replayed: u64,
    /// Zenoh refused to send.
    pub send_failures: u64,
    /// Connections the TLS listener refused, by reason (`cell_ipc::REFUSALS`).
    pub refused: [u64; cell_ipc::REFUSAL_KINDS],
    /// Peers with a certificate name other than the other host's.
    pub unexpected_peers: u64,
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
    pub(crate) fn messages(&self) -> u64 {
        self.sent + self.received
    }
}

/// One arm's side of a bridge, given a turn of the loop.
pub(crate) trait Step {
    /// Takes what arrived on both sides and forwards it; with `beat`, also sends a
    /// heartbeat.
    fn step(&mut self, now: Instant, beat: bool, counters: &mut Counters) -> anyhow::Result<()>;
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
    match heard {
        link::Heard::Stale | link::Heard::LostStale => counters.stale += 1,
        link::Heard::OutOfRange => counters.out_of_range += 1,
        _ => {}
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

/// Whether `replay` takes a frame of `stamp`; counts a refusal.
fn fresh(replay: &mut Replay, stamp: frame::Stamp, now: Instant, counters: &mut Counters) -> bool {
    match replay.take(stamp, now) {
        Ok(()) => true,
        Err(Replayed::Again | Replayed::PastSession) => {
            counters.replayed += 1;
            false
        }
    }
}

/// One message envelope from `bytes`, taken from `inbox`: its correlation id and wire
/// frame when it counts, and whether hearing it ended the link as it was (the caller ends
/// what was in flight).
pub(crate) fn hear_message<'a>(
    link: &mut link::Link,
    inbox: &mut Inbox,
    arm: &str,
    bytes: &'a [u8],
    now: Instant,
    counters: &mut Counters,
) -> (Option<(u64, &'a [u8])>, bool) {
    match frame::open(bytes) {
        Ok(frame::Envelope::Message {
            generation,
            stamp,
            correlation,
            frame,
        }) => {
            if !fresh(&mut inbox.replay, stamp, now, counters) {
                return (None, false);
            }
            match hear(link, arm, generation, None, now, counters) {
                link::Heard::Current => (Some((correlation, frame)), false),
                link::Heard::LostThenCurrent => (Some((correlation, frame)), true),
                link::Heard::Stale | link::Heard::OutOfRange => (None, false),
                link::Heard::LostStale => (None, true),
            }
        }
        _ => {
            counters.malformed += 1;
            (None, false)
        }
    }
}

/// Takes every heartbeat waiting in `beats`; true when one ended the link as it was.
pub(crate) fn hear_beats(
    beats: &mut Inbox,
    link: &mut link::Link,
    arm: &str,
    now: Instant,
    counters: &mut Counters,
) -> bool {
    let mut lost = false;
    while let Some(bytes) = beats.next() {
        match frame::open(&bytes) {
            Ok(frame::Envelope::Heartbeat { generation, stamp }) => {
                if !fresh(&mut beats.replay, stamp, now, counters) {
                    continue;
                }
                let heard = hear(link, arm, generation, Some(stamp.session), now, counters);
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

/// A command the bridge answers itself: refused, for `why`.
pub(crate) fn command_refused(command: &ExecutorCommand, why: &str) -> CommandAck {
    CommandAck {
        sequence: command.sequence,
        accepted: 0,
        mode: ExecutorMode::Fault.code(),
        text: FixedText::truncated(why),
    }
}
