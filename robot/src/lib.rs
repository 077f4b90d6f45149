//! The robot both processes share: the manipulator from its URDF, the gripper box model,
//! and the check that a cell's arms stand clear of each other.
//! - [`RobotModel::from_urdf_str`] / [`RobotModel::builtin`]: links, joints, limits and
//!   collision primitives from a URDF (the single source of those facts).
//! - [`RobotModel::forward`]: every link frame for joint values (drawing, collision);
//!   [`RobotModel::flange`]: just the flange frame (kinematics, planning).
//! - [`GripperModel`]: the Robotiq 2F-85 as boxes in the flange frame, with its TCP.
//!
//! Inverse kinematics is the planner's (`cell-planner::kinematics`); forward kinematics
//! lives here because the executor draws the arm with it too.

mod forward;
mod gripper;
mod model;
mod spacing;

pub use forward::LinkPoses;
pub use gripper::{GripperBox, GripperModel};
pub use spacing::{ArmsInTheWay, arms_in_each_others_way};
/// The arm's rest pose, where the executor's simulated arm and `egm-sim` start: flange
/// pointing down above the workspace (rad).
pub const HOME: [f64; JOINT_COUNT] = [0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];

pub use model::{
    IRB140_URDF, JOINT_COUNT, JointModel, LinkModel, Primitive, RobotModel, RobotModelError, Shape,
};
