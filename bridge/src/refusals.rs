//! Refusals seen: connections the TLS listener refused, and peers that connected with an
//! unexpected certificate name.
//!
//! Zenoh gives the application no event for a refused handshake; it logs one warning per
//! refusal (target `zenoh_link_tls`, "… Hint: increase the system open file limit."). A
//! tracing layer ([`RefusalLayer`]) reads those and counts them by reason
//! ([`cell_ipc::REFUSALS`]). Peers whose link carries another certificate name than the
//! other host's role come from the connectivity API ([`PeerWatch`]). [`Refusals::report`]
//! prints what is new at most every ten seconds.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use cell_ipc::{REFUSAL_KINDS, REFUSALS};
use tracing::field::{Field, Visit};
use tracing_subscriber::layer::Context;

/// How often refusals are said, at most: the first at once, then what came since, every
/// so often (a misconfigured host retrying all day writes a line per this, not per try).
const SAY_EVERY: Duration = Duration::from_secs(10);

/// The reason index of a TLS listener's warning text, if it is a refused connection.
pub fn classify(text: &str) -> Option<usize> {
    if !text.contains("Hint: increase the system open file limit") {
        return None;
    }
    let checks: [(&[&str], usize); 6] = [
        (&["InvalidContentType", "corrupt message"], 0),
        (&["no certificates"], 1),
        (&["UnknownIssuer", "BadSignature"], 2),
        (&["expired", "Expired"], 3),
        (&["not valid yet", "NotValidYet"], 4),
        (&["timed out", "timeout", "Elapsed", "deadline"], 5),
    ];
    Some(
        checks
            .iter()
            .find(|(words, _)| words.iter().any(|w| text.contains(w)))
            .map_or(6, |(_, index)| *index),
    )
}

#[derive(Debug, Default)]
struct Tally {
    refused: [u64; REFUSAL_KINDS],
    last_text: String,
}

type Shared = Arc<Mutex<Tally>>;

fn add(tally: &Shared, index: usize, text: &str) {
    if let Ok(mut tally) = tally.lock() {
        tally.refused[index] += 1;
        tally.last_text = text.to_string();
    }
}

/// The counts the tracing layer (Zenoh's threads) keeps, and what the bridge's loop said
/// of them last.
#[derive(Debug, Default)]
pub struct Refusals {
    tally: Shared,
    said: [u64; REFUSAL_KINDS],
    said_at: Option<Instant>,
}

impl Refusals {
    /// Refused connections so far, by reason.
    pub fn counts(&self) -> [u64; REFUSAL_KINDS] {
        self.tally.lock().map_or([0; REFUSAL_KINDS], |t| t.refused)
    }

    /// Says what was refused since it last spoke, at most once every [`SAY_EVERY`].
    pub fn report(&mut self, now: Instant) {
        if self
            .said_at
            .is_some_and(|t| now.duration_since(t) < SAY_EVERY)
        {
            return;
        }
        let (counts, last) = match self.tally.lock() {
            Ok(t) => (t.refused, t.last_text.clone()),
            Err(_) => return,
        };
        if counts == self.said {
            return;
        }
        let new: Vec<String> = (0..REFUSAL_KINDS)
            .filter(|&i| counts[i] > self.said[i])
            .map(|i| format!("{} {}", counts[i] - self.said[i], REFUSALS[i]))
            .collect();
        eprintln!(
            "bridge: refused connections: {} (total {}; the last said: {})",
            new.join(", "),
            counts.iter().sum::<u64>(),
            last.trim_end_matches(". Hint: increase the system open file limit.")
        );
        self.said = counts;
        self.said_at = Some(now);
    }

    /// The layer that feeds these counts.
    pub fn layer(&self) -> RefusalLayer {
        RefusalLayer(self.tally.clone())
    }
}

/// Counts the TLS listener's refusals from Zenoh's log events.
pub struct RefusalLayer(Shared);

struct Message(String);

impl Visit for Message {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.0 = value.to_string();
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

impl<S: tracing::Subscriber> tracing_subscriber::Layer<S> for RefusalLayer {
    fn enabled(&self, metadata: &tracing::Metadata<'_>, _: Context<'_, S>) -> bool {
        *metadata.level() <= tracing::Level::WARN && metadata.target().starts_with("zenoh_link_tls")
    }

    fn on_event(&self, event: &tracing::Event<'_>, _: Context<'_, S>) {
        let mut message = Message(String::new());
        event.record(&mut message);
        if let Some(index) = classify(&message.0) {
            add(&self.0, index, &message.0);
        }
    }
}

/// Installs the counting layer as the process's tracing subscriber (once; a second call
/// keeps the first).
pub fn install(refusals: &Refusals) {
    use tracing_subscriber::layer::SubscriberExt;
    let subscriber = tracing_subscriber::registry().with(refusals.layer());
    let _ = tracing::subscriber::set_global_default(subscriber);
}

type LinkEvents = zenoh::session::LinkEventsListener<
    zenoh::handlers::FifoChannelHandler<zenoh::session::LinkEvent>,
>;

/// Every link the session opens, checked for the certificate name it carries.
pub struct PeerWatch {
    events: LinkEvents,
    expected: String,
    /// Links of another name so far.
    pub unexpected: u64,
}

impl PeerWatch {
    /// Watches `session`'s links for certificate names other than `expected`.
    pub fn new(session: &zenoh::Session, expected: String) -> anyhow::Result<Self> {
        use zenoh::Wait;
        let events = session
            .info()
            .link_events_listener()
            .history(true)
            .wait()
            .map_err(|e| anyhow::anyhow!("cannot watch the Zenoh links: {e}"))?;
        Ok(Self {
            events,
            expected,
            unexpected: 0,
        })
    }

    /// Takes the links opened since the last look.
    pub fn look(&mut self) {
        while let Ok(Some(event)) = self.events.try_recv() {
            if event.kind() != zenoh::sample::SampleKind::Put {
                continue;
            }
            let link = event.link();
            let name = link.auth_identifier().unwrap_or("");
            if name != self.expected {
                self.unexpected += 1;
                eprintln!(
                    "bridge: a peer at {} presented certificate name `{name}`, not `{}`: access control lets nothing of it through ({} such so far)",
                    link.dst(),
                    self.expected,
                    self.unexpected
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_listeners_warnings_are_sorted_by_reason() {
        let hint = ". Hint: increase the system open file limit.";
        let cases = [
            ("received corrupt message of type InvalidContentType", 0),
            ("peer sent no certificates", 1),
            ("invalid peer certificate: UnknownIssuer", 2),
            (
                "invalid peer certificate: certificate expired: verification time 1 (UNIX), but certificate is not valid after 0 (1 seconds ago)",
                3,
            ),
            ("invalid peer certificate: certificate not valid yet: 5", 4),
            ("something else went wrong", 6),
        ];
        for (text, index) in cases {
            assert_eq!(classify(&format!("{text}{hint}")), Some(index), "{text}");
        }
        // Other warnings of the listener are not refusals.
        assert_eq!(classify("Error getting client cert common name: x"), None);
    }

    #[test]
    fn a_burst_is_said_once_and_the_summary_names_each_reason() {
        let mut refusals = Refusals::default();
        for _ in 0..3 {
            add(&refusals.tally, 0, "x");
        }
        add(&refusals.tally, 2, "y");
        assert_eq!(
            cell_ipc::refusal_summary(&refusals.counts()),
            "4 (3 not TLS, 1 a certificate of another CA)"
        );
        let t0 = Instant::now();
        refusals.report(t0);
        assert_eq!(refusals.said, refusals.counts());
        add(&refusals.tally, 1, "z");
        refusals.report(t0 + Duration::from_millis(10));
        assert_ne!(refusals.said, refusals.counts(), "within a second: not yet");
        refusals.report(t0 + SAY_EVERY);
        assert_eq!(refusals.said, refusals.counts());
    }
}
