//! Range and consistency checks on a parsed [`CellConfig`]. Every check names its key and
//! what is allowed; all problems are collected, not just the first.

mod cell;
mod checker;
mod executor;
mod hardware;
mod planner;

use crate::cell::CellConfig;
use crate::error::Problem;
pub(crate) use checker::Checker;

pub use cell::MAX_ARM_NAME_LEN;

/// All problems of `config`; empty when it is usable.
pub fn validate(config: &CellConfig) -> Vec<Problem> {
    let mut c = Checker::default();
    hardware::check_robot_and_gripper(&mut c, config);
    hardware::check_table_pin_workspace(&mut c, config);
    planner::check_planner(&mut c, config);
    executor::check_executor_and_logging(&mut c, config);
    cell::check_arms(&mut c, config);
    cell::check_bridge(&mut c, config);
    cell::check_physics_and_tasks(&mut c, config);
    crate::ros::check_ros(&mut c, config);
    c.problems
}
