//! The `[ros]` section: the cell's face towards ROS 2 (`cell-ros`, DDS/RTPS as Fast DDS
//! speaks it), its defaults and its checks.

use serde::{Deserialize, Serialize};

use crate::validate::Checker;

/// How ROS 2 sees the cell (`[ros]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RosConfig {
    /// `cell run` starts and supervises `cell-ros` (on the planner's host).
    pub enabled: bool,
    /// The DDS domain (`ROS_DOMAIN_ID` on the ROS 2 side), 0 … 232.
    pub domain_id: u16,
    /// The IPv4 address of the network interface DDS discovery and data use: the
    /// loopback by default, so only processes of this host see the cell.
    pub interface: String,
    /// `/joint_states` messages per second, at most the executor's rate.
    pub joint_state_rate_hz: f64,
    /// Who may move the arms over ROS 2: `"off"` (states only; every trajectory refused,
    /// with why) or `"when_idle"` (trajectories run when the arm has no cell task and are
    /// refused while it runs one; a cell task waits while one runs).
    pub control: String,
    /// Where each arm's trajectory controller interface is, `{arm}` standing for its name.
    pub controller_namespace: String,
}

impl Default for RosConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            domain_id: 0,
            interface: "127.0.0.1".into(),
            joint_state_rate_hz: 100.0,
            control: "off".into(),
            controller_namespace: "/{arm}/joint_trajectory_controller".into(),
        }
    }
}

/// The highest domain id whose RTPS ports (7400 + 250 × id + …) fit a UDP port.
pub const MAX_DOMAIN_ID: u16 = 232;

/// The `[ros]` section.
pub(crate) fn check_ros(c: &mut Checker, config: &crate::CellConfig) {
    let ros = &config.ros;
    if ros.domain_id > MAX_DOMAIN_ID {
        c.fail(
            "ros.domain_id",
            ros.domain_id.to_string(),
            format!("must be 0 … {MAX_DOMAIN_ID} (the DDS domains whose ports fit UDP), as ROS_DOMAIN_ID"),
        );
    }
    if ros.interface.parse::<std::net::Ipv4Addr>().is_err() {
        c.fail(
            "ros.interface",
            format!("\"{}\"", ros.interface),
            "must be the IPv4 address of one of this host's interfaces, e.g. \"127.0.0.1\" (loopback: this host only) or \"10.0.0.5\"",
        );
    }
    if !["off", "when_idle"].contains(&ros.control.as_str()) {
        c.fail(
            "ros.control",
            format!("\"{}\"", ros.control),
            "must be \"off\" (ROS 2 watches the arms) or \"when_idle\" (ROS 2 trajectories run on an arm without a cell task)",
        );
    }
    let ns = &ros.controller_namespace;
    let valid = ns.starts_with('/')
        && !ns.ends_with('/')
        && ns.replace("{arm}", "arm").split('/').skip(1).all(|part| {
            !part.is_empty()
                && part
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
                && !part.starts_with(|ch: char| ch.is_ascii_digit())
        });
    if !valid || (config.arms.len() > 1 && !ns.contains("{arm}")) {
        c.fail(
            "ros.controller_namespace",
            format!("\"{ns}\""),
            "must be an absolute ROS 2 namespace of letters, digits and '_' (each part not starting with a digit), with {arm} for the arm's name when the cell has several arms, e.g. \"/{arm}/joint_trajectory_controller\"",
        );
    }
    c.range(
        "ros.joint_state_rate_hz",
        ros.joint_state_rate_hz,
        1.0,
        config.executor.rate_hz.max(1.0),
        false,
        "Hz (at most executor.rate_hz: a state is published once)",
    );
}
