//! The cell file: its types, reading it and validating it, shared by the planner and the
//! executor.
//!
//! - [`Cell::load`] / [`Cell::embedded`] / [`parse_str`]: read and validate a cell file
//!   (TOML); every error names the file, line, key, the value given and what is allowed.
//! - [`CellConfig`]: the typed cell description; [`DEFAULT_CELL_TOML`] is the embedded
//!   default, also shipped as `config/cell.toml`.
//!
//! The robot the file names (URDF, forward kinematics, gripper boxes) is `cell-robot`'s;
//! where a process's rerun data goes is `cell-recording`'s.

mod cell;
mod defaults;
mod error;
mod load;
mod per_joint;
mod ros;
mod tasks;
mod validate;

pub use cell::*;
pub use error::{ConfigError, Problem};
pub use load::{Cell, CellSource, DEFAULT_CELL_TOML, parse_str};
pub use per_joint::PerJoint;
pub use ros::{MAX_DOMAIN_ID, RosConfig};
pub use tasks::{DEFAULT_TASKS_TOML, TaskConfig, parse_tasks, parse_tasks_or_none, task_problems};
pub use validate::{MAX_ARM_NAME_LEN, validate};
