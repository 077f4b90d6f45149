//! The QoS of the face's endpoints, as the ROS 2 drivers a user knows set theirs.

use std::time::Duration;

use ros2_client::QosProfile;
use ros2_client::qos::{Durability, History, WhenFull};

/// State topics (`/joint_states`, speed scaling, gripper opening): joint_state_broadcaster's
/// system-default QoS, reliable, volatile, the last 10. A send never waits: a reader that
/// cannot keep up misses states (and the send counts as failed) instead of slowing the face.
pub fn state() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// Services and command topics: reliable, volatile, a few deep (rclcpp's service default).
pub fn services() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(100)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// An action's status: transient-local, so a client that joins late sees the last array.
pub fn latched() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(100)))
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// How long the loop sleeps at most between looks at the actions and the executors (it
/// wakes on SIGINT/SIGTERM too): a goal's segments go out within it.
pub const TURN: Duration = Duration::from_millis(5);
