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
}

impl Default for RosConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            domain_id: 0,
            interface: "127.0.0.1".into(),
            joint_state_rate_hz: 100.0,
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
    c.range(
        "ros.joint_state_rate_hz",
        ros.joint_state_rate_hz,
        1.0,
        config.executor.rate_hz.max(1.0),
        false,
        "Hz (at most executor.rate_hz: a state is published once)",
    );
}
