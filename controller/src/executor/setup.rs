//! An executor and its arm's driver built from the cell file, as the `executor` binary,
//! the loop benchmark and the tests use them.

use cell_config::CellConfig;
use cell_ipc::services::MAX_SEGMENTS_IN_FLIGHT;
use cell_robot::{GripperModel, RobotModel};
use nalgebra::Isometry3;

use super::control_loop::ChannelSizes;
use super::{Executor, ExecutorSettings, GoalTolerance};
use crate::driver::egm::EgmSettings;
use crate::driver::hand::{ExactHand, Hand};
use crate::driver::{EgmDriver, RobotDriver, SimDriver};
use crate::trajectory::{Continuity, MotionLimits};

pub use cell_robot::HOME;

/// How far beyond the gripper's reach a part pose may lie (m): a part may rest a little
/// outside what the arm can take, never kilometres away.
const PART_REACH_MARGIN_M: f64 = 0.25;

/// Segments the executor keeps queued ahead of the active one.
pub const QUEUE_CAPACITY: usize = MAX_SEGMENTS_IN_FLIGHT;

/// Commands handed to the control thread and not yet answered.
const COMMANDS_IN_FLIGHT: usize = 16;

/// What every segment for an arm at `base` must stay within (the URDF's position and
/// speed limits, the cell file's acceleration limits, timing caps, the stroke, the reach).
pub fn motion_limits(
    config: &CellConfig,
    robot: &RobotModel,
    gripper: &GripperModel,
    base: &Isometry3<f64>,
) -> MotionLimits {
    let b = base.translation.vector;
    MotionLimits {
        lower_rad: robot.lower_limits(),
        upper_rad: robot.upper_limits(),
        velocity_rad_s: robot.velocity_limits(),
        acceleration_rad_s2: config.robot.acceleration_limits_rad_s2,
        jerk_rad_s3: config.robot.jerk_limits_rad_s3,
        max_duration_s: config.executor.max_segment_duration_s,
        min_interval_s: config.executor.min_waypoint_interval_s,
        stroke_m: gripper.stroke_m(),
        base_m: [b.x, b.y, b.z],
        part_reach_m: robot.flange_reach_bound_m()
            + config.gripper.tcp_offset_m
            + PART_REACH_MARGIN_M,
        rest_velocity_rad_s: config.executor.velocity_continuity_tolerance_rad_s.0,
    }
}

/// The control logic's settings from the cell file.
pub fn executor_settings(config: &CellConfig, robot: &RobotModel) -> ExecutorSettings {
    let e = &config.executor;
    let stop = e.stop_deceleration_fraction;
    let stop_deceleration = config.robot.acceleration_limits_rad_s2.map(|a| a * stop);
    ExecutorSettings {
        path_tolerance_rad: e.path_tolerance_rad.0,
        continuity: Continuity {
            position_rad: e.continuity_tolerance_rad.0,
            velocity_rad_s: e.velocity_continuity_tolerance_rad_s.0,
        },
        goal: GoalTolerance {
            position_rad: e.goal_tolerance_rad.0,
            velocity_rad_s: e.goal_velocity_rad_s.0,
            time_s: e.goal_time_s,
        },
        stop_deceleration_rad_s2: stop_deceleration,
        // A hair inside the limit, for rounding.
        ramp_acceleration_rad_s2: stop_deceleration.map(|a| a * (1.0 - 1e-9)),
        tick_s: 1.0 / e.rate_hz,
        stroke_m: config.gripper.stroke_m,
        lower_rad: robot.lower_limits(),
        upper_rad: robot.upper_limits(),
        queue_capacity: QUEUE_CAPACITY,
        underrun_timeout_s: e.underrun_timeout_s,
        rest_time_s: config.physics.rest_time_s,
        settle_timeout_s: config.physics.settle_timeout_s,
    }
}

/// How many inputs may be in flight between the executor's threads.
pub fn channel_sizes() -> ChannelSizes {
    ChannelSizes {
        segments: 2 * MAX_SEGMENTS_IN_FLIGHT,
        commands: COMMANDS_IN_FLIGHT,
        executor_queue: QUEUE_CAPACITY,
    }
}

/// The control logic and a simulated IRB140 + 2F-85 at `base`, resting at [`HOME`].
/// (With `[gripper] driver = "robotiq"`, the first arm's gripper; see [`arm`].)
pub fn simulated_arm(
    config: &CellConfig,
    robot: RobotModel,
    base: Isometry3<f64>,
) -> anyhow::Result<(Executor, SimDriver)> {
    simulated_arm_with(config, robot, base, hand(config, 0)?)
}

fn simulated_arm_with(
    config: &CellConfig,
    robot: RobotModel,
    base: Isometry3<f64>,
    hand: Hand,
) -> anyhow::Result<(Executor, SimDriver)> {
    let settings = executor_settings(config, &robot);
    let driver = SimDriver::new(robot, hand, base, HOME);
    let executor = Executor::new(settings, &driver.state());
    Ok((executor, driver))
}

/// The hand the cell file asks for, for the `index`-th arm. The physics hand's thread
/// only fails to start when the process cannot make threads at all; the exact hand stands
/// in then, and says so. A Robotiq gripper that does not activate is an error.
fn hand(config: &CellConfig, index: usize) -> anyhow::Result<Hand> {
    let tick_s = 1.0 / config.executor.rate_hz;
    match Hand::for_cell(config, tick_s, index) {
        Ok(hand) => Ok(hand),
        Err(e) if config.gripper.driver == "robotiq" => Err(e),
        Err(e) => {
            eprintln!("executor: cannot start the physics thread ({e}); the part attaches by rule");
            Ok(Hand::exact(ExactHand::new(GripperModel::new(
                config.gripper.clone(),
            ))))
        }
    }
}

/// The control logic and the `index`-th arm's driver as `executor.driver` says: the
/// simulated arm at [`HOME`], or an EGM driver on the arm's port once its robot reports
/// itself ready (`waiting` is told why every few seconds until then, and gives up by
/// returning false).
pub fn arm(
    config: &CellConfig,
    robot: RobotModel,
    base: Isometry3<f64>,
    index: usize,
    waiting: impl FnMut(&crate::driver::NotReady) -> bool,
) -> anyhow::Result<(Executor, Box<dyn RobotDriver>)> {
    let hand = hand(config, index)?;
    if config.executor.driver != "egm" {
        let (executor, driver) = simulated_arm_with(config, robot, base, hand)?;
        return Ok((executor, Box::new(driver)));
    }
    let egm = &config.executor.egm;
    let egm_settings = EgmSettings {
        port: egm.port_of(index),
        robot_ip: egm.robot_address.parse()?,
        timeout: std::time::Duration::from_millis(u64::from(egm.timeout_ms)),
    };
    let mut driver = EgmDriver::bind(egm_settings.clone(), robot, hand, base).map_err(|e| {
        anyhow::anyhow!(
            "cannot listen for EGM on udp port {}: {e} (another process on the port? set [executor.egm] port)",
            egm_settings.port
        )
    })?;
    driver.wait_until_ready(std::time::Duration::from_secs(3), waiting)?;
    let settings = executor_settings(config, driver.robot_model());
    let executor = Executor::new(settings, &driver.state());
    Ok((executor, Box::new(driver)))
}
