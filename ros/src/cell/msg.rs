//! The cell's own interfaces (`ros/interfaces/cell_msgs`), field for field in the order of
//! their definitions (the CDR layout; their type hashes are checked against the package
//! the tests generate from the same files).

use ros2_client::builtin_interfaces::Time;
use ros2_client::message::Message;
use serde::{Deserialize, Serialize};

use crate::follow::msg::Quaternion;

/// `cell_msgs/msg/TablePose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TablePose {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    pub placement: u32,
}

/// The goal of `cell_msgs/action/MovePart`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MoveGoal {
    pub name: String,
    pub arm: String,
    pub object: String,
    pub scale: f64,
    pub has_from: bool,
    pub from_pose: TablePose,
    pub to_pose: TablePose,
    pub support: String,
}

/// Its result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MoveResult {
    pub success: bool,
    pub outcome: String,
    pub reason: String,
    pub text: String,
    pub position_error: f64,
    pub angle_error: f64,
    pub regrasps: u32,
    pub retries: u32,
}

impl MoveResult {
    /// A result that did not get as far as a pose error.
    pub fn ended(outcome: &str, reason: &str, text: &str) -> Self {
        Self {
            success: false,
            outcome: outcome.into(),
            reason: reason.into(),
            text: text.into(),
            position_error: f64::NAN,
            angle_error: f64::NAN,
            regrasps: 0,
            retries: 0,
        }
    }
}

/// Its feedback.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MoveFeedback {
    pub phase: String,
    pub percent: f64,
    pub regrasps: u32,
}

impl Message for MoveGoal {}
impl Message for MoveResult {}
impl Message for MoveFeedback {}

/// `geometry_msgs/msg/Point`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// `cell_msgs/msg/ArmWorld`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmWorld {
    pub arm: String,
    pub mode: String,
    pub plan_id: u64,
    pub part_object: String,
    pub part_scale: f64,
    pub part_status: String,
    pub part_pose: Pose,
    pub gripper_opening: f64,
}

/// `cell_msgs/msg/WorldState`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldState {
    pub stamp: Time,
    pub arms: Vec<ArmWorld>,
}

/// The request of `cell_msgs/srv/Command`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandRequest {
    pub command: String,
    pub arm: String,
    pub speed_percent: f64,
    pub task: String,
}

/// Its response.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandResponse {
    pub accepted: bool,
    pub message: String,
}

impl Message for CommandRequest {}
impl Message for CommandResponse {}
