//! What the `planner` binary's subcommands compute, as library functions so tests can call
//! them without spawning the binary. Each returns the JSON text the command prints.

mod kinematics;

pub use kinematics::{PoseCommand, forward, inverse, parse_joints, parse_pose};
