//! Cell configuration and the robot model shared by the planner and the executor.
//!
//! - [`Cell::load`] / [`Cell::embedded`] / [`parse_str`]: read and validate a cell file
//!   (TOML); every error names the file, line, key, the value given and what is allowed.
//! - [`CellConfig`]: the typed cell description; [`DEFAULT_CELL_TOML`] is the embedded
//!   default, also shipped as `config/cell.toml`.
//! - [`robot`]: the IRB140 from its URDF (links, limits, collision primitives, forward
//!   kinematics) and the Robotiq 2F-85 box model.

mod cell;
mod defaults;
mod error;
mod load;
pub mod recording;
pub mod robot;
mod tasks;
mod validate;

pub use cell::*;
pub use error::{ConfigError, Problem};
pub use load::{Cell, CellSource, DEFAULT_CELL_TOML, parse_str};
pub use tasks::{DEFAULT_TASKS_TOML, TaskConfig, parse_tasks};
pub use validate::{MAX_ARM_NAME_LEN, validate};
