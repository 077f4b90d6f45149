//! Planning one placement request (paper §III-C, DESIGN §6.6): from a start placement at
//! one table pose to a goal placement at another, through intermediate placements.
//!
//! - [`CellModel`] (from [`crate::cell`]): what stays fixed for an arm: robot,
//!   kinematics, hand, fixtures.
//! - [`RequestPlanner`]: the API the planner process serves: cached parts, one call per
//!   request, sequence plus motion.
//! - [`plan_sequence`]: the request's regrasp graph ([`build_graph`]), searched by the
//!   graph's lazy repair ([`crate::graph::lazy_repair`]) with IK and collision checks
//!   ([`moment`]) at every pick-up and place-down moment only for grasps on the candidate
//!   path.
//! - [`MotionStream`]: a request's motion planned a piece at a time ahead of the arm,
//!   repaired in flight when a piece fails.

mod held;
mod moments;
mod planner;
mod sequence;
mod stream;

pub use crate::cell::{CellModel, MotionParameters};
pub use crate::graph::{
    Banned, Moment, MomentCache, NodeKey, RegraspPlan, Search, SearchStats, Transfer, TransferKey,
};
pub use held::FIRST_PLACES;
pub use moments::{MomentFailure, moment, moment_flanges};
pub use planner::{PlanReport, Rejections, RequestPlanner, RequestTimings};
pub use sequence::{
    InvalidRequest, PlanFailure, PlanRequest, RequestEnd, SupportMode, TablePose, build_graph,
    plan_sequence,
};
pub use stream::{BLOCK_MOVE_ENV, BlockMoves, MotionStream, Repair, StreamFailure};

#[cfg(test)]
mod tests;

/// The default cell's first arm and the precomputed `object`, for tests.
#[cfg(test)]
pub(crate) fn test_cell(object: &str) -> (crate::graph::PartPlan, CellModel) {
    let config = cell_config::CellConfig::default();
    let robot = cell_robot::RobotModel::builtin().expect("builtin robot");
    let cell = CellModel::new(&config, robot, &config.arms[0]);
    let gripper = cell_robot::GripperModel::new(config.gripper.clone());
    let settings = crate::graph::PartSettings::from_config(&config);
    (
        crate::graph::PartPlan::compute(object, &settings, &gripper).expect("part"),
        cell,
    )
}
