//! The cell description: one TOML file, one [`CellConfig`].
//!
//! Every section and every key has a default (the embedded default cell), so a user file
//! only states what differs. Unknown keys are errors, not silently ignored: a typo in a
//! safety-relevant value must never fall back to a default unnoticed.
//!
//! Units: metres, radians and seconds unless a key's suffix says otherwise
//! (`_m`, `_rad`, `_rad_s`, `_rad_s2`, `_s`, `_hz`, `_deg`).

use serde::{Deserialize, Serialize};

use crate::PerJoint;

/// A whole robot cell: the arm, its gripper, the table and pin, and the software around them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CellConfig {
    pub robot: RobotConfig,
    pub gripper: GripperConfig,
    pub table: TableConfig,
    pub pin: PinConfig,
    pub workspace: WorkspaceConfig,
    pub planner: PlannerConfig,
    pub executor: ExecutorConfig,
    pub logging: LoggingConfig,
    pub bridge: BridgeConfig,
    pub physics: PhysicsConfig,
    pub tasks: TaskSettings,
    /// The face towards ROS 2 (`cell-ros`).
    pub ros: crate::RosConfig,
    /// The arms of the cell; each is served by one executor process addressed by its name.
    #[serde(rename = "arm")]
    pub arms: Vec<ArmConfig>,
}

/// The manipulator model and the limits the URDF does not carry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// `"builtin"` for the embedded IRB140 model, or a URDF path relative to the cell file.
    pub urdf: String,
    /// Per-joint acceleration limits (rad/s²). ABB publishes none for the IRB140; the default
    /// is twice each joint's speed limit per second.
    pub acceleration_limits_rad_s2: [f64; 6],
    /// Per-joint jerk limits (rad/s³). None published either; the default builds each
    /// joint's full acceleration over 20 ms (five of the robot's 4 ms EGM cycles), so the
    /// commanded acceleration never changes within one cycle: 50 × the acceleration limit.
    pub jerk_limits_rad_s3: [f64; 6],
}

/// The Robotiq 2F-85 box model (gripper frame: z = approach, y = jaw opening, origin at the
/// flange).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GripperConfig {
    /// Largest jaw opening (m).
    pub stroke_m: f64,
    /// Distance from the flange to the grasp centre along the approach axis (m).
    pub tcp_offset_m: f64,
    /// Palm box size along x, y, z (m); it spans z = 0 … size z from the flange.
    pub palm_size_m: [f64; 3],
    /// Finger box width along x (m).
    pub finger_width_m: f64,
    /// Finger box thickness along y (m).
    pub finger_thickness_m: f64,
    /// Finger boxes span this z range from the flange (m).
    pub finger_z_range_m: [f64; 2],
    /// Pad box size along x, y, z (m).
    pub pad_size_m: [f64; 3],
    /// Pad centre height from the flange (m).
    pub pad_center_z_m: f64,
    /// Pad centre lies at |y| = opening/2 + this (m).
    pub pad_offset_m: f64,
    /// Jaw closing/opening speed (m/s).
    pub jaw_speed_m_s: f64,
    /// `"sim"`: the jaws simulated in the executor beside the part; `"robotiq"`: a
    /// Robotiq 2F-85 over Modbus (`[gripper.robotiq]`).
    pub driver: String,
    pub robotiq: RobotiqConfig,
}

/// A Robotiq 2F-85 over Modbus RTU (RS-485) or Modbus TCP.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotiqConfig {
    /// `"tcp"` (a gateway or robot-side bridge) or `"rtu"` (RS-485 through a serial port).
    pub transport: String,
    /// Modbus TCP server of the first arm's gripper, `host:port`; the i-th `[[arm]]` uses
    /// port + i.
    pub address: String,
    /// Serial device for RTU (one arm: one gripper on the line).
    pub device: String,
    /// RTU line speed (8N1).
    pub baud: u32,
    /// Modbus unit (slave) id of the gripper.
    pub unit_id: u8,
    /// No valid answer for this long faults the arm with `gripper_silent` (ms).
    pub timeout_ms: u32,
    /// Status reads per second.
    pub poll_hz: f64,
    /// Grip force request, rFR (0 … 255).
    pub force: u8,
    /// Longest wait for the activation (and the stroke calibration after it) (s).
    pub activation_timeout_s: f64,
    /// `cell run` starts one `gripper-sim` per arm; false: a real gripper answers.
    pub simulate: bool,
}

impl RobotiqConfig {
    /// The Modbus TCP address of the `index`-th arm's gripper (port + index), if
    /// `address` is `host:port`.
    pub fn address_of(&self, index: usize) -> Option<String> {
        let (host, port) = self.address.rsplit_once(':')?;
        let port: u16 = port.parse().ok()?;
        let port = port.checked_add(u16::try_from(index).ok()?)?;
        Some(format!("{host}:{port}"))
    }
}

/// The flat table. The world frame is the robot base frame; the table top is at `surface_z_m`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TableConfig {
    /// Height of the table top in the robot base frame (m).
    pub surface_z_m: f64,
    /// Table top extent along x (m): [min, max].
    pub x_range_m: [f64; 2],
    /// Table top extent along y (m): [min, max].
    pub y_range_m: [f64; 2],
    /// Slab thickness, for drawing and collision (m).
    pub thickness_m: f64,
}

/// The vertical support pin on the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PinConfig {
    /// Pin height above the table top (m).
    pub length_m: f64,
    /// Pin radius (m).
    pub radius_m: f64,
    /// Where the pin stands on the table, x and y in the robot base frame (m).
    pub position_m: [f64; 2],
    /// The pin's top: `"flat"` (a cut cylinder: a part leaning on it touches its rim) or
    /// `"round"` (a hemisphere of the pin's radius ending at `length_m`).
    pub tip: String,
}

/// The simulated cell's physics (rapier3d): frictions, the part's density, the step and
/// the contact model, and when a released part counts as at rest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Simulate the hand and the part in a physics world. False: the part attaches when
    /// the jaws close near it and stays exactly where it is released (no measurement).
    pub enabled: bool,
    /// Coulomb friction coefficients; a contact uses the smaller of its two bodies'.
    pub table_friction: f64,
    pub pin_friction: f64,
    pub part_friction: f64,
    /// Jaw pads' friction (a held part is welded; this acts while the jaws close).
    pub pad_friction: f64,
    /// Uniform density of the part (kg/m³); 1,050 is printed ABS or PLA at full infill.
    pub part_density_kg_m3: f64,
    /// Physics steps per second at least: each control tick runs the smallest whole number
    /// of equal steps that reaches this rate (Hz).
    pub rate_hz: f64,
    /// Solver substeps per physics step.
    pub substeps: u32,
    /// Contact stiffness as a natural frequency (Hz), between two moving bodies and
    /// against the fixed table and pin.
    pub contact_frequency_hz: f64,
    pub static_contact_frequency_hz: f64,
    /// A grasp is made when both pads are this close to the part (m); the jaws stop there.
    pub grasp_contact_m: f64,
    /// The simulated hand pushing a part it does not hold harder than this, as a mean over
    /// 20 ms, is a collision (N): the arm stops where it touched and faults
    /// `hand_collision`, as a robot's collision detection would. Closing jaws push a part
    /// across the table with well under 1 N; a finger landing on a part presses it with
    /// hundreds; a light part falling onto the fingers, a few.
    pub hand_collision_force_n: f64,
    /// A part is at rest when slower than both speeds for `rest_time_s`.
    pub rest_speed_m_s: f64,
    pub rest_angular_speed_rad_s: f64,
    pub rest_time_s: f64,
    /// After a plan's last motion the executor waits this long at most for the part to
    /// come to rest before it reports the plan complete (s).
    pub settle_timeout_s: f64,
    /// Fault injection: the simulated part is set this far from where its task says (a
    /// feeder's or an operator's error), x, y, z in the world frame (m).
    pub part_offset_m: [f64; 3],
    /// Fault injection: the simulated table top (and the pin on it, and the parts set on
    /// it) stands this far above the cell file's `table.surface_z_m`; negative is below (a
    /// height calibration error) (m).
    pub table_offset_m: f64,
}

/// How a task's outcome is judged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskSettings {
    /// A task is done when its part rests this close to its goal (mm, degrees);
    /// otherwise it fails with `part_off_goal`.
    pub goal_tolerance_mm: f64,
    pub goal_tolerance_deg: f64,
    /// An aborted task (not one an operator stopped or cancelled) is run again this many
    /// times at most, from where the world state has its part (after the cell put a held
    /// part down).
    pub retries: u32,
}

/// The workspace grid of the experiments (paper §IV-A).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorkspaceConfig {
    /// Extent along x (m): [min, max].
    pub x_range_m: [f64; 2],
    /// Extent along y (m): [min, max].
    pub y_range_m: [f64; 2],
    /// Grid square size (m).
    pub cell_size_m: f64,
    /// Trials per grid corner.
    pub trials_per_point: u32,
}

/// Regrasp planner parameters (DESIGN §6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Grid step of the pin-contact surface samples (m).
    pub sample_step_m: f64,
    /// Samples closer than this to a face border are dropped (m).
    pub edge_margin_m: f64,
    /// Planar stability: d/h must be at least this (dimensionless).
    pub stability_margin: f64,
    /// Friction coefficient at the pin and at the jaw pads.
    pub friction_mu: f64,
    /// Keep only pin placements that stay put in a physics check: as placed, under the
    /// planner's model and the cell's, and disturbed by 1 mm and 1° each way under
    /// `robust_model`.
    pub robust_placements: bool,
    /// The contact model of the disturbed check: "cell" (the cell file's frictions, the
    /// default) or "planner" (the planner's own: a frictionless table, `friction_mu` at
    /// the pin; keeps about half as many leans).
    pub robust_model: String,
    /// Which lean each hull edge keeps among its candidates: "paper" (the highest centre
    /// of mass, the paper's rule) or "margin" (the widest support margin: the centre of
    /// mass farthest inside its support triangle, over its height).
    pub lean_choice: String,
    /// Rotations sampled about each grasp's jaw axis.
    pub grasp_density: u32,
    /// Grid step of grasp contact centres on each face pair's overlap (m).
    pub grasp_sample_step_m: f64,
    /// Yaw angles tried at the intermediate spot.
    pub yaw_samples: u32,
    /// Intermediate spot relative to the object's position, x and y (m).
    pub intermediate_offset_m: [f64; 2],
    /// Straight-line approach/retreat along the gripper's approach axis (m).
    pub approach_distance_m: f64,
    /// Vertical lift after a pick and before a place (m).
    pub lift_distance_m: f64,
    /// Largest TCP displacement between two collision checks along a motion (m).
    pub collision_step_m: f64,
    /// How far (rad, any joint) the corners of a detour are cut so the arm turns them at
    /// speed instead of stopping; each blend is collision-checked, and a corner whose blend
    /// is not clear is kept. 0 (the default, see the README): the arm stops at every corner.
    pub blend_tolerance_rad: f64,
    /// Scale of built-in objects (1.0 = 100 %).
    pub object_scale: f64,
    /// `planner serve` aborts a plan with `executor_stalled` when its executor's state
    /// shows no progress on it for this long (s).
    pub stall_timeout_s: f64,
    /// Serving: one request's planning ends `plan_timeout` after this long (s).
    pub plan_timeout_s: f64,
    /// Serving: how many distinct plans each request compares by execution time (the
    /// motion's duration), the cheapest executed; 1 takes the first found (fastest to plan).
    pub alternatives: u32,
    /// Serving: what becomes of a part a stopped task left in the hand: `"put_down"` (the
    /// cell puts it in the nearest stable placement before anything else) or
    /// `"plan_from_hand"` (a next task that moves it on from where it is plans from the
    /// grip, beginning with a place; with no such task it is put down).
    pub held_part: String,
}

/// The longest support pin the cell file, `planner placements` and the experiment sweep
/// accept (m).
pub const PIN_LENGTH_MAX_M: f64 = 0.5;

/// Motion executor parameters (DESIGN §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExecutorConfig {
    /// Control loop rate (Hz).
    pub rate_hz: f64,
    /// Abort and hold when measured and commanded joints differ by more than this (rad;
    /// one value, or six: J1 … J6).
    pub path_tolerance_rad: PerJoint,
    /// A segment's first waypoint must be within this of the current command (rad).
    pub continuity_tolerance_rad: PerJoint,
    /// A plan is done only once every joint is this close to its last waypoint (rad) ...
    pub goal_tolerance_rad: PerJoint,
    /// ... and slower than this (rad/s) ...
    pub goal_velocity_rad_s: PerJoint,
    /// ... within this long after its last segment's clock ends (s); otherwise it is
    /// aborted with `goal_tolerance_violated`.
    pub goal_time_s: f64,
    /// Deceleration used for a controlled stop, as a fraction of the acceleration limits.
    pub stop_deceleration_fraction: f64,
    /// Try SCHED_FIFO at this priority (1–99); 0 disables the attempt.
    pub realtime_priority: u32,
    /// CPU to pin the control thread to; -1 leaves it unpinned.
    pub cpu: i32,
    /// With real-time priority, also keep the CPUs out of deep idle states while the
    /// executor runs (`/dev/cpu_dma_latency` = 0 µs), as cyclictest does; false saves power.
    pub low_latency_idle: bool,
    /// A segment's first waypoint velocity must be within this of the motion it
    /// continues (rad/s; at rest: of zero).
    pub velocity_continuity_tolerance_rad_s: PerJoint,
    /// Longest segment the executor accepts (s).
    pub max_segment_duration_s: f64,
    /// Shortest time between two waypoints of a segment (s).
    pub min_waypoint_interval_s: f64,
    /// After a stream underrun the arm holds on the path this long for the plan's next
    /// segment; then the plan is aborted with `underrun` (s).
    pub underrun_timeout_s: f64,
    /// `"sim"`: the simulated IRB140 in the executor process; `"egm"`: a robot controller
    /// over ABB Externally Guided Motion (`[executor.egm]`).
    pub driver: String,
    pub egm: EgmConfig,
}

/// ABB Externally Guided Motion: where the robot controllers' messages come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EgmConfig {
    /// UDP port the first arm's executor listens on; the i-th `[[arm]]` uses port + i.
    pub port: u16,
    /// The controller's IP address: datagrams from anywhere else are counted and dropped.
    pub robot_address: String,
    /// No robot message for this long faults the arm with `robot_silent` (ms).
    pub timeout_ms: u32,
    /// `cell run` starts one simulated controller (`egm-sim`) per arm; false: a real
    /// controller sends, and `cell run` waits for it.
    pub simulate_robot: bool,
}

impl EgmConfig {
    /// The UDP port of the `index`-th arm.
    pub fn port_of(&self, index: usize) -> u16 {
        self.port.saturating_add(index as u16)
    }
}

/// Where rerun data goes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoggingConfig {
    /// `"file"`, `"spawn"`, `"connect"` or `"none"`.
    pub sink: String,
    /// `.rrd` path for the file sink, relative to the working directory.
    pub path: String,
    /// Viewer address for the connect sink.
    pub url: String,
    /// Robot, part and joint-series samples per second the executor logs (a rate limit).
    pub state_rate_hz: f64,
    /// Samples the control thread may queue for its logger before it drops (and counts).
    pub queue_capacity: u32,
    /// Logged data rerun may hold before the logger waits for the sink (MiB).
    pub memory_limit_mib: u32,
}

/// Arms on other hosts: which they are, and how the hosts' bridges reach each other over
/// Zenoh (`cell-bridge`; one per host).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BridgeConfig {
    /// Arms whose executors run on another host. On the planner's host `cell run` starts
    /// no executor for them but a bridge; on their host `cell run --arms-only` starts their
    /// executors and a bridge. Empty: everything runs on one host, no bridge.
    pub remote_arms: Vec<String>,
    /// Zenoh endpoints of the bridge on the planner's host.
    pub planner_host: BridgeEndpoints,
    /// Zenoh endpoints of the bridge on the arms' host.
    pub arm_host: BridgeEndpoints,
    /// Nothing heard from the other host's bridge for this long: the link is lost. The
    /// arms stop on their paths and hold, the planner aborts their tasks with `link_lost`
    /// (s).
    pub link_timeout_s: f64,
    /// Who may use the link between the hosts.
    pub security: BridgeSecurity,
}

/// How the hosts' bridges know each other (`[bridge.security]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BridgeSecurity {
    /// `"mtls"`: both hosts prove who they are with a certificate of the cell's own CA,
    /// over `tls/` endpoints, and each may send only what its role sends (the default).
    /// `"none"`: plain `tcp/`, anyone who reaches the port can drive the arms; must be
    /// written out, and every start warns.
    pub mode: String,
    /// The folder `cell certs init` wrote: `ca.pem` and this host's `planner.pem` /
    /// `planner.key` or `arms.pem` / `arms.key`. Relative to the cell file's folder.
    pub certs: String,
}

impl BridgeSecurity {
    /// True when the link is mutually authenticated (`mode = "mtls"`).
    pub fn is_mtls(&self) -> bool {
        self.mode == "mtls"
    }
}

/// Where one host's bridge listens and whom it connects to (Zenoh endpoints such as
/// `tls/10.0.0.1:7447`, or `tcp/…` with `security.mode = "none"`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BridgeEndpoints {
    pub listen: Vec<String>,
    pub connect: Vec<String>,
}

/// One arm of the cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmConfig {
    /// Executor address: services are `cell/<name>/…`. Letters, digits, `-` and `_`.
    pub name: String,
    /// Robot base position in the world (m).
    #[serde(default)]
    pub base_position_m: [f64; 3],
}
