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

/// How long the loop may sleep when nothing is due (it wakes on SIGINT/SIGTERM too).
pub const IDLE: Duration = Duration::from_millis(50);
