//! The fixed parts of a cell for one arm: robot, kinematics, hand and fixtures. A leaf
//! that motion generation and request planning both build on.

use cell_config::{ArmConfig, CellConfig};
use cell_robot::{GripperModel, JOINT_COUNT, LinkPoses, RobotModel};
use nalgebra::Isometry3;

use crate::collision::{CollisionWorld, Fixtures};
use crate::kinematics::{ArmKinematics, Joints};

/// Motion settings from the cell file.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionParameters {
    pub approach_distance_m: f64,
    pub lift_distance_m: f64,
    pub collision_step_m: f64,
    /// How far a detour's corners may be cut (rad, any joint); 0 keeps them.
    pub blend_tolerance_rad: f64,
    pub yaw_samples: u32,
    pub intermediate_offset_m: [f64; 2],
    pub acceleration_limits_rad_s2: [f64; JOINT_COUNT],
    pub jerk_limits_rad_s3: [f64; JOINT_COUNT],
    /// The executor refuses waypoints closer in time than this (s).
    pub min_waypoint_interval_s: f64,
}

/// Robot, kinematics, hand and fixtures of one arm's cell.
pub struct CellModel {
    pub robot: RobotModel,
    pub kinematics: ArmKinematics,
    pub gripper: GripperModel,
    pub fixtures: Fixtures,
    pub world: CollisionWorld,
    /// Robot base in the world.
    pub base: Isometry3<f64>,
    pub params: MotionParameters,
    /// Where the arm waits between tasks: flange pointing down above the workspace.
    pub home: Joints,
}

impl CellModel {
    /// The cell of `arm` as `config` describes it, with the pin where the config puts it.
    pub fn new(config: &CellConfig, robot: RobotModel, arm: &ArmConfig) -> Self {
        let fixtures = Fixtures {
            table_surface_z_m: config.table.surface_z_m,
            table_x_range_m: config.table.x_range_m,
            table_y_range_m: config.table.y_range_m,
            table_thickness_m: config.table.thickness_m,
            pin_xy_m: Some(config.pin.position_m),
            pin_length_m: config.pin.length_m,
            pin_radius_m: config.pin.radius_m,
        };
        let p = &config.planner;
        let params = MotionParameters {
            approach_distance_m: p.approach_distance_m,
            lift_distance_m: p.lift_distance_m,
            collision_step_m: p.collision_step_m,
            blend_tolerance_rad: p.blend_tolerance_rad,
            yaw_samples: p.yaw_samples,
            intermediate_offset_m: p.intermediate_offset_m,
            acceleration_limits_rad_s2: config.robot.acceleration_limits_rad_s2,
            jerk_limits_rad_s3: config.robot.jerk_limits_rad_s3,
            min_waypoint_interval_s: config.executor.min_waypoint_interval_s,
        };
        let gripper = GripperModel::new(config.gripper.clone());
        let [x, y, z] = arm.base_position_m;
        Self {
            kinematics: ArmKinematics::irb140(&robot),
            world: CollisionWorld::new(&robot, &gripper, &fixtures),
            robot,
            gripper,
            fixtures,
            base: Isometry3::translation(x, y, z),
            params,
            home: [0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0],
        }
    }

    /// Every link frame in the world for joint values `q`.
    pub fn links_in_world(&self, q: &Joints) -> LinkPoses {
        let mut links = self.robot.forward(q);
        for pose in &mut links.0 {
            *pose = self.base * *pose;
        }
        links
    }

    /// The same cell with the pin moved to `xy` (or removed), as the paper's experiments
    /// put it beside each trial's position.
    pub fn with_pin_at(&self, xy: Option<[f64; 2]>) -> CollisionWorld {
        let fixtures = Fixtures {
            pin_xy_m: xy,
            ..self.fixtures
        };
        CollisionWorld::new(&self.robot, &self.gripper, &fixtures)
    }
}
