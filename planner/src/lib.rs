//! The regrasp planner of the cell (paper §III, DESIGN §6).
//!
//! - [`kinematics`]: IRB140 inverse kinematics within the URDF's limits.
//! - [`cli`]: what the `planner` subcommands print, callable from tests.

pub mod cli;
pub mod kinematics;
