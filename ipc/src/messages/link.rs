//! `cell/<arm>/link`: what the bridge on the planner's host knows of the link to a remote
//! arm's host. Only for arms the cell file names in `bridge.remote_arms`.

use iceoryx2::prelude::ZeroCopySend;

use super::{MessageError, MessageProblem, finite};

/// The link to one remote arm, published by the local bridge many times a second.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("cell::LinkState.v2")]
pub struct LinkState {
    /// Counts up with every sample: a reader whose count stops has lost the bridge itself.
    pub sequence: u64,
    /// 1 while the other host's bridge is heard from, 0 when the link is lost.
    pub up: u32,
    /// The bridge's process id (same host as its readers).
    pub bridge_pid: u32,
    /// Times the link was lost since the bridge started.
    pub losses: u64,
    /// How long since the other host was last heard from (s); −1 before it ever was.
    pub silent_s: f64,
    /// Connections the bridge's TLS listener refused since it started, by reason
    /// ([`REFUSALS`] names each index).
    pub refused: [u64; REFUSAL_KINDS],
    /// Peers that connected with a certificate of the cell's CA but another name than the
    /// other host's role: the access control lets nothing of theirs through.
    pub unexpected_peers: u64,
}

/// "3 (2 not TLS, 1 no client certificate)", or "0": refused connections by reason.
pub fn refusal_summary(counts: &[u64; REFUSAL_KINDS]) -> String {
    let total: u64 = counts.iter().sum();
    if total == 0 {
        return "0".into();
    }
    let parts: Vec<String> = (0..REFUSAL_KINDS)
        .filter(|&i| counts[i] > 0)
        .map(|i| format!("{} {}", counts[i], REFUSALS[i]))
        .collect();
    format!("{total} ({})", parts.join(", "))
}

/// How many reasons [`LinkState::refused`] tells apart.
pub const REFUSAL_KINDS: usize = 7;

/// Why a connection was refused, by its index in [`LinkState::refused`].
pub const REFUSALS: [&str; REFUSAL_KINDS] = [
    "not TLS",
    "no client certificate",
    "a certificate of another CA",
    "an expired certificate",
    "a certificate not valid yet",
    "no handshake in time",
    "another handshake failure",
];

impl LinkState {
    /// Checks the flag and the number; returns whether the link is up.
    pub fn validate(&self) -> Result<bool, MessageError> {
        const M: &str = "LinkState";
        if self.up > 1 {
            return Err(MessageError::new(
                M,
                "up",
                MessageProblem::NotAFlag(self.up),
            ));
        }
        finite(M, "silent_s", &[self.silent_s])?;
        Ok(self.up == 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flag_and_the_silence_are_checked() {
        let up = LinkState {
            up: 1,
            ..LinkState::default()
        };
        assert_eq!(up.validate(), Ok(true));
        assert_eq!(LinkState::default().validate(), Ok(false));
        let bad_flag = LinkState { up: 2, ..up };
        assert!(bad_flag.validate().is_err());
        let bad_time = LinkState {
            silent_s: f64::NAN,
            ..up
        };
        assert!(bad_time.validate().is_err());
    }
}
