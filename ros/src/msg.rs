//! The ROS 2 messages the face sends, as their CDR encoding lays them out: field for field,
//! in the order of their `.msg` definitions (serde drives the encoding, so the order of the
//! struct fields is the wire's).

use ros2_client::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

/// `std_msgs/msg/Float64`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Float64 {
    pub data: f64,
}

/// A message type's ROS 2 name, `package/msg/Type`, split as ros2-client takes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TypeName {
    pub package: &'static str,
    pub name: &'static str,
}

impl TypeName {
    /// `package/msg/Name`, as ROS 2 tools print it.
    pub fn ros_name(&self) -> String {
        format!("{}/msg/{}", self.package, self.name)
    }
}

pub const JOINT_STATE: TypeName = TypeName {
    package: "sensor_msgs",
    name: "JointState",
};
pub const FLOAT64: TypeName = TypeName {
    package: "std_msgs",
    name: "Float64",
};
