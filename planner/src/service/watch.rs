//! Watching an arm's executor: is its process alive, does it make progress on the plan,
//! and for an arm on another host, what this host's bridge says of the link to it
//! (`<root>/<arm>/link`).

use std::time::{Duration, Instant};

use cell_config::CellConfig;
use cell_ipc::services::{self, LinkSubscriber};
use cell_ipc::{JointState, LinkState, ServiceNames};
use iceoryx2::node::Node;

/// An executor whose state has not advanced for this long is gone if its process is, and
/// frozen or starved (given the stall timeout) if not.
pub const EXECUTOR_TIMEOUT: Duration = Duration::from_millis(50);

/// The link to a remote arm's host, as this host's bridge reports it.
pub(super) struct RemoteLink {
    subscriber: LinkSubscriber,
    latest: Option<LinkState>,
    advanced_at: Instant,
    /// Silence this long means lost: the bridge's link timeout.
    pub(super) timeout: Duration,
}

impl RemoteLink {
    pub(super) fn new(
        config: &CellConfig,
        node: &Node<services::Ipc>,
        names: &ServiceNames,
        arm: &str,
    ) -> anyhow::Result<Self> {
        Ok(Self {
            subscriber: services::link_subscriber(node, names, arm)?,
            latest: None,
            advanced_at: Instant::now(),
            timeout: Duration::from_secs_f64(config.bridge.link_timeout_s),
        })
    }

    /// Takes the bridge's newest word; true when it counts a loss since the last one (a
    /// loss and return between two looks, or one only the other host saw).
    pub(super) fn poll(&mut self) -> anyhow::Result<bool> {
        let mut lost_meanwhile = false;
        if let Some(sample) = self.subscriber.latest()? {
            let state = *sample.payload();
            if state.validate().is_ok() {
                if self.latest.is_none_or(|l| l.sequence != state.sequence) {
                    self.advanced_at = Instant::now();
                }
                lost_meanwhile = self
                    .latest
                    .is_some_and(|l| l.bridge_pid == state.bridge_pid && l.losses < state.losses);
                self.latest = Some(state);
            }
        }
        Ok(lost_meanwhile)
    }

    /// Why the arm cannot be reached now; `None` while the link is up.
    pub(super) fn lost(&self) -> Option<String> {
        match self.latest {
            None => {
                Some("no bridge to its host runs here (start `cell run`, which starts one)".into())
            }
            Some(l) if self.advanced_at.elapsed() > self.timeout => Some(format!(
                "the bridge to its host (pid {}) has said nothing for {:.1} s",
                l.bridge_pid,
                self.advanced_at.elapsed().as_secs_f64()
            )),
            Some(l) if l.up == 0 && l.silent_s < 0.0 => {
                Some("its host's bridge has not been heard from yet".into())
            }
            Some(l) if l.up == 0 => Some(format!(
                "the link to its host is lost (its bridge was not heard for {:.2} s)",
                l.silent_s
            )),
            Some(_) => None,
        }
    }
}

/// What changes while an executor makes progress on a plan: the segment and waypoint it
/// is at and where it commands the arm (a dwell moves the jaws, not the arm, but ends in
/// about a second).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Progress {
    plan: u64,
    segment: u32,
    waypoint: u32,
    mode: u32,
    commanded_rad: [f64; 6],
}

impl Progress {
    pub(super) fn of(state: &JointState) -> Self {
        Self {
            plan: state.active_plan_id,
            segment: state.active_segment,
            waypoint: state.active_waypoint,
            mode: state.mode,
            commanded_rad: state.commanded_positions_rad,
        }
    }
}

/// Whether process `pid` exists and has not exited (a zombie has exited).
pub(super) fn process_alive(pid: u32) -> bool {
    if pid == 0 {
        return false;
    }
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state letter follows the command name in parentheses.
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.trim_start().chars().next())
            .is_some_and(|state| state != 'Z' && state != 'X'),
        Err(_) => false,
    }
}

/// Why `id` cannot be a new plan on the executor that published `state`: it already ran
/// one by that id, which would read as done (or ended) at once.
pub(super) fn reused_plan_id(state: Option<JointState>, id: u64, arm: &str) -> Option<String> {
    let s = state?;
    // 0 is "none" in these fields.
    [s.active_plan_id, s.last_completed_plan_id, s.last_aborted_plan_id]
        .iter()
        .any(|&used| used != 0 && used == id)
        .then(|| {
            format!(
                "request id {id} was already used with arm `{arm}`'s executor (pid {}); give every request a new id",
                s.executor_pid
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_id_the_executor_already_ran_is_refused_with_its_reason() {
        let state = JointState {
            last_completed_plan_id: 7,
            last_aborted_plan_id: 9,
            executor_pid: 42,
            ..JointState::default()
        };
        for used in [7, 9] {
            let text = reused_plan_id(Some(state), used, "arm1").expect("refused");
            assert!(text.contains(&format!("request id {used}")), "{text}");
            assert!(text.contains("pid 42"), "{text}");
        }
        assert_eq!(reused_plan_id(Some(state), 8, "arm1"), None);
        assert_eq!(reused_plan_id(None, 7, "arm1"), None);
        assert_eq!(reused_plan_id(Some(state), 0, "arm1"), None);
    }
}
