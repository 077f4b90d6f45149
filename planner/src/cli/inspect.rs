//! `planner inspect`: one object's placements, grasps and placement graph in rerun.

use cell_config::CellConfig;
use cell_robot::RobotModel;

use super::SupportModeArg;
use crate::plan::{RequestPlanner, SupportMode};
use crate::viz::PlanLog;

/// Logs the object to `log` and says what was logged.
pub fn inspect(
    config: &CellConfig,
    robot: RobotModel,
    object: &str,
    scale: Option<f64>,
    support: SupportModeArg,
    log: &mut PlanLog,
) -> anyhow::Result<String> {
    let scale = scale.unwrap_or(config.planner.object_scale);
    let mut planner = RequestPlanner::new(config, robot, &config.arms[0]);
    let (part, _) = planner.part(object, scale)?;
    let support = SupportMode::from(support);
    log.object(&part, support);
    log.flush();
    let (planar, pin) = match support {
        SupportMode::Planar => (part.planar.len(), 0),
        SupportMode::Pin => (0, part.pin.len()),
        SupportMode::Mixed => (part.planar.len(), part.pin.len()),
    };
    Ok(format!(
        "{}: logged {planar} planar and {pin} pin placements with their grasps ({} grasps in all) and the placement graph",
        part.object.name,
        part.grasps.len()
    ))
}
