//! What the `planner` binary's subcommands compute, as library functions so tests can call
//! them without spawning the binary. Each returns the text the command prints.

mod experiment;
mod inspect;
mod kinematics;
mod parts;
mod plan;
mod progress;

pub use experiment::{ExperimentCommand, SweepArg, merge_experiment, run_experiment};
pub use inspect::inspect;
pub use kinematics::{PoseCommand, forward, inverse, parse_joints, parse_pose};
pub use parts::{PlacementsCommand, SupportArg, export_mesh, grasp_parameters, grasps, placements};
pub use plan::{PlanCommand, SupportModeArg, parse_table_pose, plan};
pub use progress::slow;
