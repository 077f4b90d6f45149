//! Default values of every key. `config/cell.toml` states the same values with comments;
//! a test keeps the two equal.

use crate::PerJoint;
use crate::cell::*;

/// IRB140 joint speed limits (deg/s), DESIGN §4; the URDF carries them too.
const SPEED_LIMITS_DEG_S: [f64; 6] = [200.0, 200.0, 260.0, 360.0, 360.0, 450.0];

impl Default for CellConfig {
    fn default() -> Self {
        Self {
            robot: RobotConfig::default(),
            gripper: GripperConfig::default(),
            table: TableConfig::default(),
            pin: PinConfig::default(),
            workspace: WorkspaceConfig::default(),
            planner: PlannerConfig::default(),
            executor: ExecutorConfig::default(),
            logging: LoggingConfig::default(),
            bridge: BridgeConfig::default(),
            physics: PhysicsConfig::default(),
            tasks: TaskSettings::default(),
            ros: crate::RosConfig::default(),
            arms: vec![ArmConfig {
                name: "arm1".into(),
                base_position_m: [0.0; 3],
            }],
        }
    }
}

impl Default for RobotConfig {
    fn default() -> Self {
        // No published acceleration limits: twice the speed limit per second, rounded to 4
        // decimals so the TOML file can state the same numbers.
        let acceleration_limits_rad_s2 =
            SPEED_LIMITS_DEG_S.map(|v| (2.0 * v.to_radians() * 1e4).round() / 1e4);
        Self {
            urdf: "builtin".into(),
            acceleration_limits_rad_s2,
            jerk_limits_rad_s3: acceleration_limits_rad_s2.map(|a| (a * 50.0 * 1e4).round() / 1e4),
        }
    }
}

impl Default for GripperConfig {
    fn default() -> Self {
        Self {
            stroke_m: 0.085,
            tcp_offset_m: 0.130,
            palm_size_m: [0.075, 0.085, 0.094],
            finger_width_m: 0.027,
            finger_thickness_m: 0.012,
            finger_z_range_m: [0.055, 0.112],
            pad_size_m: [0.022, 0.00635, 0.0375],
            pad_center_z_m: 0.130,
            pad_offset_m: 0.0032,
            jaw_speed_m_s: 0.1,
            driver: "sim".into(),
            robotiq: RobotiqConfig::default(),
        }
    }
}

impl Default for RobotiqConfig {
    fn default() -> Self {
        Self {
            transport: "tcp".into(),
            address: "127.0.0.1:5020".into(),
            device: "/dev/ttyUSB0".into(),
            baud: 115_200,
            unit_id: 9,
            timeout_ms: 100,
            poll_hz: 100.0,
            force: 100,
            activation_timeout_s: 10.0,
            simulate: true,
        }
    }
}

impl Default for TableConfig {
    fn default() -> Self {
        Self {
            surface_z_m: 0.0,
            x_range_m: [0.15, 0.95],
            y_range_m: [-0.6, 0.6],
            thickness_m: 0.04,
        }
    }
}

impl Default for PinConfig {
    fn default() -> Self {
        Self {
            length_m: 0.03,
            radius_m: 0.003,
            position_m: [0.45, 0.30],
            tip: "flat".into(),
        }
    }
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            table_friction: 0.4,
            pin_friction: 0.5,
            part_friction: 0.5,
            pad_friction: 1.0,
            part_density_kg_m3: 1050.0,
            rate_hz: 1000.0,
            substeps: 8,
            contact_frequency_hz: 240.0,
            static_contact_frequency_hz: 480.0,
            grasp_contact_m: 0.0002,
            hand_collision_force_n: 20.0,
            rest_speed_m_s: 0.001,
            rest_angular_speed_rad_s: 0.01,
            rest_time_s: 0.2,
            settle_timeout_s: 3.0,
            part_offset_m: [0.0; 3],
            table_offset_m: 0.0,
        }
    }
}

impl Default for TaskSettings {
    fn default() -> Self {
        Self {
            goal_tolerance_mm: 2.0,
            goal_tolerance_deg: 2.0,
            retries: 0,
        }
    }
}

impl Default for WorkspaceConfig {
    fn default() -> Self {
        Self {
            x_range_m: [0.2, 0.8],
            y_range_m: [-0.4, 0.4],
            cell_size_m: 0.04,
            trials_per_point: 10,
        }
    }
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            sample_step_m: 0.005,
            edge_margin_m: 0.005,
            stability_margin: 0.1,
            friction_mu: 0.5,
            robust_placements: true,
            robust_model: "cell".to_string(),
            lean_choice: "paper".to_string(),
            grasp_density: 8,
            grasp_sample_step_m: 0.01,
            yaw_samples: 8,
            intermediate_offset_m: [0.0, 0.2],
            approach_distance_m: 0.05,
            lift_distance_m: 0.05,
            collision_step_m: 0.002,
            blend_tolerance_rad: 0.0,
            object_scale: 1.0,
            stall_timeout_s: 10.0,
            plan_timeout_s: 10.0,
            alternatives: 1,
            held_part: "put_down".to_string(),
        }
    }
}

impl Default for ExecutorConfig {
    fn default() -> Self {
        Self {
            rate_hz: 250.0,
            path_tolerance_rad: PerJoint::all(0.05),
            continuity_tolerance_rad: PerJoint::all(0.01),
            goal_tolerance_rad: PerJoint::all(0.005),
            goal_velocity_rad_s: PerJoint::all(0.01),
            goal_time_s: 1.0,
            stop_deceleration_fraction: 1.0,
            realtime_priority: 80,
            cpu: -1,
            low_latency_idle: true,
            velocity_continuity_tolerance_rad_s: PerJoint::all(0.01),
            max_segment_duration_s: 120.0,
            min_waypoint_interval_s: 0.001,
            underrun_timeout_s: 5.0,
            driver: "sim".into(),
            egm: EgmConfig::default(),
        }
    }
}

impl Default for EgmConfig {
    fn default() -> Self {
        Self {
            port: 6511,
            robot_address: "127.0.0.1".into(),
            timeout_ms: 20,
            simulate_robot: true,
        }
    }
}

impl Default for LoggingConfig {
    fn default() -> Self {
        Self {
            sink: "file".into(),
            path: "out/cell.rrd".into(),
            url: "rerun+http://127.0.0.1:9876/proxy".into(),
            state_rate_hz: 50.0,
            queue_capacity: 1024,
            memory_limit_mib: 64,
        }
    }
}

impl Default for BridgeConfig {
    fn default() -> Self {
        Self {
            remote_arms: Vec::new(),
            planner_host: BridgeEndpoints {
                listen: vec!["tls/127.0.0.1:7447".into()],
                connect: Vec::new(),
            },
            arm_host: BridgeEndpoints {
                listen: Vec::new(),
                connect: vec!["tls/127.0.0.1:7447".into()],
            },
            link_timeout_s: 0.5,
            security: BridgeSecurity::default(),
        }
    }
}

impl Default for BridgeSecurity {
    fn default() -> Self {
        Self {
            mode: "mtls".into(),
            certs: "certs".into(),
        }
    }
}
