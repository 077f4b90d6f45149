//! Frames had before: each key's receiver keeps the sender's session and the highest
//! sequence it took from it, and refuses a frame it has had (a replay) or one of an older
//! session while the current one is alive (a replay of a bridge that is gone).
//!
//! Sessions are the sender's start times, so a restarted bridge's is higher. A lower one is
//! taken only once the current session has been silent for the link timeout: a host whose
//! clock was set back and restarted its bridge is heard again once its old session is over.

use std::time::{Duration, Instant};

use crate::frame::Stamp;

/// Why a frame was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Replayed {
    /// This session's frame of this sequence, or an earlier one, was taken already.
    Again,
    /// Of an older session than the live one.
    PastSession,
}

/// One key's record of what it took.
#[derive(Debug)]
pub struct Replay {
    timeout: Duration,
    last: Option<(Stamp, Instant)>,
}

impl Replay {
    pub fn new(timeout: Duration) -> Self {
        Self {
            timeout,
            last: None,
        }
    }

    /// Takes `stamp` at `now`, or says why not.
    pub fn take(&mut self, stamp: Stamp, now: Instant) -> Result<(), Replayed> {
        if let Some((last, at)) = self.last {
            let alive = now.duration_since(at) <= self.timeout;
            if stamp.session == last.session && stamp.sequence <= last.sequence {
                return Err(Replayed::Again);
            }
            if stamp.session < last.session && alive {
                return Err(Replayed::PastSession);
            }
        }
        self.last = Some((stamp, now));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: Duration = Duration::from_millis(500);

    fn stamp(session: u64, sequence: u64) -> Stamp {
        Stamp { session, sequence }
    }

    #[test]
    fn a_frame_had_before_or_of_a_session_gone_is_refused() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        let mut replay = Replay::new(T);
        assert_eq!(replay.take(stamp(10, 1), t0), Ok(()));
        assert_eq!(
            replay.take(stamp(10, 5), ms(1)),
            Ok(()),
            "gaps are other keys'"
        );
        assert_eq!(replay.take(stamp(10, 5), ms(2)), Err(Replayed::Again));
        assert_eq!(replay.take(stamp(10, 3), ms(3)), Err(Replayed::Again));
        // The sender restarted: its new session starts again at 1.
        assert_eq!(replay.take(stamp(20, 1), ms(4)), Ok(()));
        assert_eq!(replay.take(stamp(10, 6), ms(5)), Err(Replayed::PastSession));
        // A refused frame does not count as heard: the live session is still session 20.
        assert_eq!(replay.take(stamp(20, 2), ms(6)), Ok(()));
        // Silent past the timeout: a lower session (a clock set back) is heard again.
        assert_eq!(replay.take(stamp(15, 1), ms(600)), Ok(()));
        assert_eq!(
            replay.take(stamp(20, 3), ms(601)),
            Ok(()),
            "higher is always newer"
        );
    }
}
