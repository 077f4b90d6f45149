//! One link between two bridges, for one arm: is the other end heard from, and which
//! frames belong to the link as it is now.
//!
//! Both ends keep a generation count. An end that hears nothing for the link timeout
//! declares the link lost and counts up; an end that hears a higher count adopts it and
//! treats that as a loss too (the other end saw one). Frames carry the sender's count, and
//! frames of a lower count are dropped: nothing sent before a loss can act after it, even
//! when TCP delivers it late once the cable is back. The link is up again when both ends
//! hear each other at the same count. A heartbeat from a new session (the other bridge
//! restarted) is a loss as well: whatever was in flight to the old one is gone.
//!
//! A count can only grow by one per loss, so a frame from the known peer session more than
//! one ahead, or any frame beyond [`GENERATION_LIMIT`], cannot be the other end's: it is
//! refused and changes nothing.

use std::time::{Duration, Instant};

/// No link counts this far (a loss every 50 ms for six years): a frame that says so is
/// refused, whoever sent it.
pub const GENERATION_LIMIT: u64 = 1 << 32;

/// What a received frame means for the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Heard {
    /// Of an older generation: drop it.
    Stale,
    /// Current: use it.
    Current,
    /// Current, and the link was lost just now (the other end saw a loss, or restarted):
    /// end what was in flight first, then use it.
    LostThenCurrent,
    /// From a new session at an older generation: end what was in flight, drop it; the
    /// new session will adopt this end's generation from its heartbeats.
    LostStale,
    /// A generation no end of this link can have counted to: drop it, nothing changes.
    OutOfRange,
}

#[derive(Debug)]
pub struct Link {
    timeout: Duration,
    generation: u64,
    peer_session: Option<u64>,
    heard_at: Option<Instant>,
    up: bool,
    losses: u64,
}

impl Link {
    pub fn new(timeout: Duration) -> Self {
        Self {
            timeout,
            generation: 0,
            peer_session: None,
            heard_at: None,
            up: false,
            losses: 0,
        }
    }

    pub fn generation(&self) -> u64 {
        self.generation
    }

    pub fn is_up(&self) -> bool {
        self.up
    }

    pub fn losses(&self) -> u64 {
        self.losses
    }

    /// The other bridge's session, once heard.
    pub fn peer_session(&self) -> Option<u64> {
        self.peer_session
    }

    /// How long since the other end was last heard from.
    pub fn silent_for(&self, now: Instant) -> Option<Duration> {
        self.heard_at.map(|t| now.duration_since(t))
    }

    fn lose(&mut self) {
        if self.up {
            self.losses += 1;
        }
        self.up = false;
    }

    /// A heartbeat of `session` or (with `None`) a message, at `generation`.
    pub fn heard(&mut self, generation: u64, session: Option<u64>, now: Instant) -> Heard {
        // A peer session heard before counts up one loss at a time; a new one (or the first)
        // may be anywhere below the limit.
        let known = match session {
            Some(s) => self.peer_session == Some(s),
            None => self.peer_session.is_some(),
        };
        let next = self.generation.saturating_add(1);
        let reach = if known {
            next
        } else {
            next.max(GENERATION_LIMIT)
        };
        if generation > reach {
            return Heard::OutOfRange;
        }
        let mut lost = false;
        if let Some(session) = session {
            if self.peer_session.is_some_and(|s| s != session) {
                // What was in flight went to the old session: end it. The new session
                // starts at generation 0 and adopts this end's from its heartbeats.
                lost = true;
                self.lose();
            }
            self.peer_session = Some(session);
        }
        if generation < self.generation {
            return if lost { Heard::LostStale } else { Heard::Stale };
        }
        if generation > self.generation {
            lost = lost || self.up;
            self.lose();
            self.generation = generation;
        }
        self.heard_at = Some(now);
        self.up = true;
        if lost {
            Heard::LostThenCurrent
        } else {
            Heard::Current
        }
    }

    /// Time passes: true when the other end has been silent too long and the link is
    /// lost just now.
    pub fn tick(&mut self, now: Instant) -> bool {
        let silent = self
            .heard_at
            .is_none_or(|t| now.duration_since(t) > self.timeout);
        if self.up && silent {
            self.lose();
            self.generation = self.generation.saturating_add(1);
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: Duration = Duration::from_millis(500);

    fn at(base: Instant, ms: u64) -> Instant {
        base + Duration::from_millis(ms)
    }

    #[test]
    fn silence_loses_the_link_and_frames_from_before_are_dropped() {
        let t0 = Instant::now();
        let mut link = Link::new(T);
        assert!(!link.is_up());
        assert_eq!(link.heard(0, Some(1), t0), Heard::Current);
        assert!(link.is_up());
        assert!(!link.tick(at(t0, 400)));
        assert!(link.tick(at(t0, 600)));
        assert!(!link.is_up());
        assert_eq!(link.generation(), 1);
        assert_eq!(link.losses(), 1);
        // The cable is back: what was queued before the loss arrives first, and is dropped.
        assert_eq!(link.heard(0, None, at(t0, 700)), Heard::Stale);
        assert_eq!(link.heard(0, Some(1), at(t0, 700)), Heard::Stale);
        assert!(!link.is_up());
        // The other end saw the loss too and counted up to the same generation.
        assert_eq!(link.heard(1, Some(1), at(t0, 750)), Heard::Current);
        assert!(link.is_up());
    }

    #[test]
    fn a_loss_seen_only_by_the_other_end_is_adopted() {
        let t0 = Instant::now();
        let mut link = Link::new(T);
        link.heard(0, Some(1), t0);
        assert_eq!(link.heard(1, Some(1), at(t0, 100)), Heard::LostThenCurrent);
        assert!(link.is_up());
        assert_eq!(link.generation(), 1);
        assert_eq!(link.losses(), 1);
        assert_eq!(link.heard(0, None, at(t0, 110)), Heard::Stale);
    }

    #[test]
    fn a_restarted_peer_ends_what_was_in_flight_and_adopts_the_generation() {
        let t0 = Instant::now();
        let mut link = Link::new(T);
        link.heard(0, Some(1), t0);
        assert!(link.tick(at(t0, 600)));
        assert_eq!(link.generation(), 1);
        // The other bridge restarted (at generation 0): a loss for what was in flight.
        assert_eq!(link.heard(0, Some(2), at(t0, 700)), Heard::LostStale);
        assert!(!link.is_up());
        // Its messages at the old count are dropped until it counts up to ours...
        assert_eq!(link.heard(0, None, at(t0, 720)), Heard::Stale);
        assert_eq!(link.heard(1, Some(2), at(t0, 750)), Heard::Current);
        assert!(link.is_up());
        assert_eq!(link.generation(), 1);
        // ...and it counts no loss of its own for adopting ours at its start.
        let mut restarted = Link::new(T);
        assert_eq!(restarted.heard(1, Some(9), at(t0, 740)), Heard::Current);
        assert_eq!(restarted.losses(), 0);
    }

    #[test]
    fn generations_no_end_can_have_reached_are_refused_and_change_nothing() {
        let t0 = Instant::now();
        let mut link = Link::new(T);
        assert_eq!(link.heard(u64::MAX, Some(1), t0), Heard::OutOfRange);
        assert_eq!(
            link.heard(GENERATION_LIMIT + 1, None, t0),
            Heard::OutOfRange
        );
        assert!(!link.is_up());
        // A fresh end adopts what the other end counted so far.
        assert_eq!(link.heard(41, Some(1), t0), Heard::Current);
        assert_eq!(link.generation(), 41);
        // From then on one loss at a time: two ahead is no loss the other end saw.
        assert_eq!(link.heard(43, Some(1), at(t0, 10)), Heard::OutOfRange);
        assert_eq!(link.heard(43, None, at(t0, 10)), Heard::OutOfRange);
        assert_eq!((link.generation(), link.losses()), (41, 0));
        assert_eq!(link.heard(42, Some(1), at(t0, 20)), Heard::LostThenCurrent);
        // The far future from a new session is refused as well, and the session is not
        // taken for a restart.
        assert_eq!(link.heard(u64::MAX, Some(7), at(t0, 30)), Heard::OutOfRange);
        assert_eq!(link.peer_session(), Some(1));
        // Counting at the limit saturates instead of overflowing.
        let mut far = Link::new(T);
        far.heard(GENERATION_LIMIT, Some(1), t0);
        for i in 1..4 {
            far.heard(far.generation(), Some(1), at(t0, 1000 * i));
            assert!(far.tick(at(t0, 1000 * i + 600)));
        }
        assert_eq!(far.generation(), GENERATION_LIMIT + 3);
    }

    #[test]
    fn a_link_never_heard_is_down_and_never_reports_a_loss() {
        let t0 = Instant::now();
        let mut link = Link::new(T);
        assert!(!link.tick(at(t0, 5000)));
        assert_eq!(link.generation(), 0);
        assert_eq!(link.losses(), 0);
    }
}
