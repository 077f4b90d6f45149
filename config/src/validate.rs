//! Range and consistency checks on a parsed [`CellConfig`]. Every check names its key and
//! what is allowed; all problems are collected, not just the first.

use crate::cell::CellConfig;
use crate::error::Problem;

/// Longest arm name; it must fit the fixed-size name fields of the IPC messages.
pub const MAX_ARM_NAME_LEN: usize = 32;

/// Collects problems by key path; lines are filled in later from the file's spans.
#[derive(Default)]
struct Checker {
    problems: Vec<Problem>,
}

impl Checker {
    fn fail(
        &mut self,
        key: impl Into<String>,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) {
        self.problems.push(Problem {
            key: key.into(),
            line: None,
            value: value.into(),
            allowed: allowed.into(),
        });
    }

    /// `lo < value <= hi` when `open_low`, else `lo <= value <= hi`.
    fn range(&mut self, key: &str, value: f64, lo: f64, hi: f64, open_low: bool, unit: &str) {
        let low_ok = if open_low { value > lo } else { value >= lo };
        if !(value.is_finite() && low_ok && value <= hi) {
            let bracket = if open_low { "(" } else { "[" };
            self.fail(
                key,
                format!("{value}"),
                format!("must be a number in {bracket}{lo}, {hi}] {unit}"),
            );
        }
    }

    fn positive(&mut self, key: &str, value: f64, hi: f64, unit: &str) {
        self.range(key, value, 0.0, hi, true, unit);
    }

    /// One value or six, each in (0, hi]; a bad one is named by its joint.
    fn per_joint(&mut self, key: &str, value: &crate::PerJoint, hi: f64, unit: &str) {
        let same = value.0.iter().all(|v| v.to_bits() == value.0[0].to_bits());
        if same {
            self.positive(key, value.0[0], hi, unit);
            return;
        }
        for (j, v) in value.0.iter().enumerate() {
            self.positive(&format!("{key}[{j}] (J{})", j + 1), *v, hi, unit);
        }
    }

    fn ordered(&mut self, key: &str, pair: [f64; 2], limit: f64) {
        let ok = pair.iter().all(|v| v.is_finite() && v.abs() <= limit) && pair[0] < pair[1];
        if !ok {
            self.fail(
                key,
                format!("[{}, {}]", pair[0], pair[1]),
                format!("must be [min, max] with min < max, both within ±{limit} m"),
            );
        }
    }

    fn count(&mut self, key: &str, value: u32, lo: u32, hi: u32) {
        if !(lo..=hi).contains(&value) {
            self.fail(
                key,
                value.to_string(),
                format!("must be a whole number from {lo} to {hi}"),
            );
        }
    }
}

/// All problems of `config`; empty when it is usable.
pub fn validate(config: &CellConfig) -> Vec<Problem> {
    let mut c = Checker::default();
    check_robot_and_gripper(&mut c, config);
    check_table_pin_workspace(&mut c, config);
    check_planner(&mut c, config);
    check_executor_and_logging(&mut c, config);
    check_arms(&mut c, config);
    check_bridge(&mut c, config);
    check_physics_and_tasks(&mut c, config);
    c.problems
}

fn check_robotiq(c: &mut Checker, config: &CellConfig) {
    let g = &config.gripper;
    if !["sim", "robotiq"].contains(&g.driver.as_str()) {
        c.fail(
            "gripper.driver",
            format!("\"{}\"", g.driver),
            "must be \"sim\" (simulated jaws) or \"robotiq\" (a 2F-85 over Modbus, [gripper.robotiq])",
        );
    }
    let r = &g.robotiq;
    if !["tcp", "rtu"].contains(&r.transport.as_str()) {
        c.fail(
            "gripper.robotiq.transport",
            format!("\"{}\"", r.transport),
            "must be \"tcp\" (Modbus TCP) or \"rtu\" (Modbus RTU on a serial line)",
        );
    }
    let arms = config.arms.len().max(1);
    let tcp_ok = (0..arms).all(|i| {
        r.address_of(i)
            .and_then(|a| a.parse::<std::net::SocketAddr>().ok())
            .is_some_and(|a| a.port() != 0)
    });
    if r.transport == "tcp" && !tcp_ok {
        c.fail(
            "gripper.robotiq.address",
            format!("\"{}\"", r.address),
            format!(
                "must be host:port with an IP address and a port from 1 that leaves port + i for each of the {arms} arm(s), e.g. \"192.168.1.11:502\""
            ),
        );
    }
    if r.transport == "rtu" && config.gripper.driver == "robotiq" && arms > 1 {
        c.fail(
            "gripper.robotiq.transport",
            "\"rtu\"",
            format!("serves one arm (one serial device); this cell has {arms}: use \"tcp\" with a gateway per gripper"),
        );
    }
    if r.transport == "rtu" && r.device.trim().is_empty() {
        c.fail(
            "gripper.robotiq.device",
            "\"\"",
            "must name the serial device, e.g. \"/dev/ttyUSB0\"",
        );
    }
    let simulated_rtu = r.transport == "rtu" && r.simulate && g.driver == "robotiq";
    if simulated_rtu && r.device.starts_with("/dev/") {
        c.fail(
            "gripper.robotiq.device",
            format!("\"{}\"", r.device),
            "with simulate = true, gripper-sim links a pseudo-terminal at this path: give one outside /dev, e.g. \"/tmp/gripper-arm1\" (or simulate = false for a real adapter)",
        );
    }
    const BAUDS: [u32; 8] = [
        9600, 19200, 38400, 57600, 115_200, 230_400, 460_800, 921_600,
    ];
    if !BAUDS.contains(&r.baud) {
        c.fail(
            "gripper.robotiq.baud",
            r.baud.to_string(),
            "must be one of 9600, 19200, 38400, 57600, 115200 (the 2F-85's), 230400, 460800, 921600",
        );
    }
    c.count("gripper.robotiq.unit_id", u32::from(r.unit_id), 1, 247);
    c.count("gripper.robotiq.timeout_ms", r.timeout_ms, 10, 10_000);
    c.range(
        "gripper.robotiq.poll_hz",
        r.poll_hz,
        1.0,
        500.0,
        false,
        "Hz",
    );
    c.positive(
        "gripper.robotiq.activation_timeout_s",
        r.activation_timeout_s,
        120.0,
        "s",
    );
}

fn check_robot_and_gripper(c: &mut Checker, config: &CellConfig) {
    if config.robot.urdf.trim().is_empty() {
        c.fail(
            "robot.urdf",
            "\"\"",
            "must be \"builtin\" or a path to a URDF file",
        );
    }
    for (i, a) in config.robot.acceleration_limits_rad_s2.iter().enumerate() {
        c.positive(
            &format!("robot.acceleration_limits_rad_s2[{i}]"),
            *a,
            200.0,
            "rad/s²",
        );
    }
    let g = &config.gripper;
    c.positive("gripper.stroke_m", g.stroke_m, 0.3, "m");
    c.positive("gripper.tcp_offset_m", g.tcp_offset_m, 0.5, "m");
    for (i, v) in g.palm_size_m.iter().enumerate() {
        c.positive(&format!("gripper.palm_size_m[{i}]"), *v, 0.5, "m");
    }
    c.positive("gripper.finger_width_m", g.finger_width_m, 0.2, "m");
    c.positive("gripper.finger_thickness_m", g.finger_thickness_m, 0.1, "m");
    let [z0, z1] = g.finger_z_range_m;
    if !(z0.is_finite() && z1.is_finite() && 0.0 <= z0 && z0 < z1 && z1 <= 0.5) {
        c.fail(
            "gripper.finger_z_range_m",
            format!("[{z0}, {z1}]"),
            "must be [start, end] with 0 <= start < end <= 0.5 m",
        );
    }
    for (i, v) in g.pad_size_m.iter().enumerate() {
        c.positive(&format!("gripper.pad_size_m[{i}]"), *v, 0.2, "m");
    }
    c.positive("gripper.pad_center_z_m", g.pad_center_z_m, 0.5, "m");
    c.range(
        "gripper.pad_offset_m",
        g.pad_offset_m,
        0.0,
        0.05,
        false,
        "m",
    );
    c.positive("gripper.jaw_speed_m_s", g.jaw_speed_m_s, 1.0, "m/s");
    check_robotiq(c, config);
}

fn check_table_pin_workspace(c: &mut Checker, config: &CellConfig) {
    let t = &config.table;
    c.range("table.surface_z_m", t.surface_z_m, -2.0, 2.0, false, "m");
    c.ordered("table.x_range_m", t.x_range_m, 5.0);
    c.ordered("table.y_range_m", t.y_range_m, 5.0);
    c.positive("table.thickness_m", t.thickness_m, 1.0, "m");

    let p = &config.pin;
    c.positive("pin.length_m", p.length_m, crate::PIN_LENGTH_MAX_M, "m");
    c.positive("pin.radius_m", p.radius_m, 0.05, "m");
    if p.tip != "flat" && p.tip != "round" {
        c.fail(
            "pin.tip",
            format!("{:?}", p.tip),
            "must be \"flat\" or \"round\"",
        );
    }
    let [px, py] = p.position_m;
    let on_table = (t.x_range_m[0]..=t.x_range_m[1]).contains(&px)
        && (t.y_range_m[0]..=t.y_range_m[1]).contains(&py);
    if !on_table {
        c.fail(
            "pin.position_m",
            format!("[{px}, {py}]"),
            format!(
                "must stand on the table: x in [{}, {}] m, y in [{}, {}] m",
                t.x_range_m[0], t.x_range_m[1], t.y_range_m[0], t.y_range_m[1]
            ),
        );
    }

    let w = &config.workspace;
    c.ordered("workspace.x_range_m", w.x_range_m, 5.0);
    c.ordered("workspace.y_range_m", w.y_range_m, 5.0);
    let shortest = (w.x_range_m[1] - w.x_range_m[0]).min(w.y_range_m[1] - w.y_range_m[0]);
    c.positive(
        "workspace.cell_size_m",
        w.cell_size_m,
        shortest.max(0.0),
        "m (at most the workspace's shorter side)",
    );
    c.count("workspace.trials_per_point", w.trials_per_point, 1, 1000);
}

fn check_planner(c: &mut Checker, config: &CellConfig) {
    let p = &config.planner;
    c.range(
        "planner.sample_step_m",
        p.sample_step_m,
        0.0005,
        0.05,
        false,
        "m",
    );
    c.range(
        "planner.edge_margin_m",
        p.edge_margin_m,
        0.0,
        0.05,
        false,
        "m",
    );
    c.range(
        "planner.stability_margin",
        p.stability_margin,
        0.0,
        1.0,
        false,
        "(d/h)",
    );
    c.positive("planner.friction_mu", p.friction_mu, 2.0, "");
    if p.robust_model != "cell" && p.robust_model != "planner" {
        c.fail(
            "planner.robust_model",
            format!("{:?}", p.robust_model),
            "must be \"cell\" (the cell file's frictions) or \"planner\" (a frictionless table)",
        );
    }
    c.count("planner.grasp_density", p.grasp_density, 1, 64);
    c.range(
        "planner.grasp_sample_step_m",
        p.grasp_sample_step_m,
        0.001,
        0.1,
        false,
        "m",
    );
    c.count("planner.yaw_samples", p.yaw_samples, 1, 360);
    for (i, v) in p.intermediate_offset_m.iter().enumerate() {
        c.range(
            &format!("planner.intermediate_offset_m[{i}]"),
            *v,
            -2.0,
            2.0,
            false,
            "m",
        );
    }
    c.positive(
        "planner.approach_distance_m",
        p.approach_distance_m,
        0.3,
        "m",
    );
    c.range(
        "planner.lift_distance_m",
        p.lift_distance_m,
        0.0,
        0.5,
        false,
        "m",
    );
    // A motion is checked at discrete steps: a step wider than the pin could jump over it.
    let pin_diameter = 2.0 * config.pin.radius_m;
    let step_limit = if pin_diameter.is_finite() && pin_diameter > 0.0 {
        pin_diameter.min(0.01)
    } else {
        0.01
    };
    c.positive(
        "planner.collision_step_m",
        p.collision_step_m,
        step_limit,
        "m (at most the pin's diameter, so no check steps over the pin)",
    );
    c.range(
        "planner.object_scale",
        p.object_scale,
        0.1,
        10.0,
        false,
        "(1.0 = 100 %)",
    );
    c.range(
        "planner.stall_timeout_s",
        p.stall_timeout_s,
        0.5,
        3600.0,
        false,
        "s",
    );
    c.range(
        "planner.plan_timeout_s",
        p.plan_timeout_s,
        0.0,
        600.0,
        true,
        "s",
    );
    c.count("planner.alternatives", p.alternatives, 1, 10);
    if p.held_part != "put_down" && p.held_part != "plan_from_hand" {
        c.fail(
            "planner.held_part",
            format!("{:?}", p.held_part),
            "must be \"put_down\" (the cell puts a part left in the hand down first) or \"plan_from_hand\" (the next task that moves it on starts from the grip)",
        );
    }
}

fn check_executor_and_logging(c: &mut Checker, config: &CellConfig) {
    let e = &config.executor;
    c.range("executor.rate_hz", e.rate_hz, 10.0, 2000.0, false, "Hz");
    c.per_joint(
        "executor.path_tolerance_rad",
        &e.path_tolerance_rad,
        1.0,
        "rad",
    );
    c.per_joint(
        "executor.continuity_tolerance_rad",
        &e.continuity_tolerance_rad,
        0.5,
        "rad",
    );
    c.per_joint(
        "executor.goal_tolerance_rad",
        &e.goal_tolerance_rad,
        0.5,
        "rad",
    );
    c.per_joint(
        "executor.goal_velocity_rad_s",
        &e.goal_velocity_rad_s,
        1.0,
        "rad/s",
    );
    c.range("executor.goal_time_s", e.goal_time_s, 0.0, 60.0, false, "s");
    c.positive(
        "executor.stop_deceleration_fraction",
        e.stop_deceleration_fraction,
        1.0,
        "(fraction of the acceleration limits)",
    );
    c.per_joint(
        "executor.velocity_continuity_tolerance_rad_s",
        &e.velocity_continuity_tolerance_rad_s,
        0.5,
        "rad/s",
    );
    for j in 0..6 {
        if e.goal_tolerance_rad.get(j) > e.path_tolerance_rad.get(j) {
            c.fail(
                "executor.goal_tolerance_rad",
                format!("{}", e.goal_tolerance_rad.get(j)),
                format!(
                    "J{}'s goal tolerance must not exceed its path tolerance ({} rad): the arm is checked against its path all the way to the goal",
                    j + 1,
                    e.path_tolerance_rad.get(j)
                ),
            );
        }
    }
    c.range(
        "executor.max_segment_duration_s",
        e.max_segment_duration_s,
        0.1,
        3600.0,
        false,
        "s",
    );
    c.range(
        "executor.min_waypoint_interval_s",
        e.min_waypoint_interval_s,
        0.0,
        0.01,
        true,
        "s",
    );
    c.range(
        "executor.underrun_timeout_s",
        e.underrun_timeout_s,
        0.1,
        600.0,
        false,
        "s",
    );
    c.count("executor.realtime_priority", e.realtime_priority, 0, 99);
    if e.cpu < -1 {
        c.fail(
            "executor.cpu",
            e.cpu.to_string(),
            "must be -1 (unpinned) or a CPU index >= 0",
        );
    }

    if !["sim", "egm"].contains(&e.driver.as_str()) {
        c.fail(
            "executor.driver",
            format!("\"{}\"", e.driver),
            "must be \"sim\" (the simulated robot) or \"egm\" (ABB EGM over UDP)",
        );
    }
    if e.driver == "egm" && e.rate_hz != 250.0 {
        c.fail(
            "executor.rate_hz",
            format!("{}", e.rate_hz),
            "must be 250 with executor.driver = \"egm\": the robot controller's EGM cycle is 4 ms",
        );
    }
    let egm = &e.egm;
    if egm.port == 0 || usize::from(egm.port) + config.arms.len() > usize::from(u16::MAX) + 1 {
        c.fail(
            "executor.egm.port",
            egm.port.to_string(),
            format!(
                "must be 1 … {} so that each of the {} arm(s) has port + i",
                usize::from(u16::MAX) + 1 - config.arms.len(),
                config.arms.len()
            ),
        );
    }
    if egm.robot_address.parse::<std::net::IpAddr>().is_err() {
        c.fail(
            "executor.egm.robot_address",
            format!("\"{}\"", egm.robot_address),
            "must be the robot controller's IP address, e.g. \"192.168.125.1\"",
        );
    }
    c.count("executor.egm.timeout_ms", egm.timeout_ms, 5, 10_000);

    let l = &config.logging;
    const SINKS: [&str; 4] = ["file", "spawn", "connect", "none"];
    if !SINKS.contains(&l.sink.as_str()) {
        c.fail(
            "logging.sink",
            format!("\"{}\"", l.sink),
            "must be one of \"file\", \"spawn\", \"connect\", \"none\"",
        );
    }
    if l.sink == "file" && l.path.trim().is_empty() {
        c.fail(
            "logging.path",
            "\"\"",
            "must name an .rrd file when logging.sink = \"file\"",
        );
    }
    c.positive("logging.state_rate_hz", l.state_rate_hz, 1000.0, "Hz");
    c.count("logging.queue_capacity", l.queue_capacity, 16, 1 << 20);
    c.count("logging.memory_limit_mib", l.memory_limit_mib, 1, 4096);
    if l.sink == "connect" && l.url.trim().is_empty() {
        c.fail("logging.url", "\"\"", "must be a viewer address such as rerun+http://127.0.0.1:9876/proxy when logging.sink = \"connect\"");
    }
}

fn check_arms(c: &mut Checker, config: &CellConfig) {
    if config.arms.is_empty() {
        c.fail("arm", "[]", "must list at least one [[arm]] with a name");
    }
    for (i, arm) in config.arms.iter().enumerate() {
        let key = format!("arm[{i}].name");
        let valid_chars = arm
            .name
            .chars()
            .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_');
        if arm.name.is_empty() || arm.name.len() > MAX_ARM_NAME_LEN || !valid_chars {
            c.fail(
                &key,
                format!("\"{}\"", arm.name),
                format!("must be 1 to {MAX_ARM_NAME_LEN} letters, digits, '-' or '_'"),
            );
        }
        if config.arms[..i].iter().any(|other| other.name == arm.name) {
            c.fail(
                &key,
                format!("\"{}\"", arm.name),
                "must be unique among the arms",
            );
        }
        for (j, v) in arm.base_position_m.iter().enumerate() {
            c.range(
                &format!("arm[{i}].base_position_m[{j}]"),
                *v,
                -10.0,
                10.0,
                false,
                "m",
            );
        }
    }
}

fn check_bridge(c: &mut Checker, config: &CellConfig) {
    let b = &config.bridge;
    for (i, arm) in b.remote_arms.iter().enumerate() {
        if !config.arms.iter().any(|a| &a.name == arm) {
            let names: Vec<&str> = config.arms.iter().map(|a| a.name.as_str()).collect();
            c.fail(
                format!("bridge.remote_arms[{i}]"),
                format!("\"{arm}\""),
                format!("must name an [[arm]] of the cell: {}", names.join(", ")),
            );
        }
        if b.remote_arms[..i].contains(arm) {
            c.fail(
                format!("bridge.remote_arms[{i}]"),
                format!("\"{arm}\""),
                "must not repeat an arm",
            );
        }
    }
    for (side, endpoints) in [("planner_host", &b.planner_host), ("arm_host", &b.arm_host)] {
        for (kind, list) in [
            ("listen", &endpoints.listen),
            ("connect", &endpoints.connect),
        ] {
            for (i, e) in list.iter().enumerate() {
                if let Err(why) = check_endpoint(e) {
                    c.fail(
                        format!("bridge.{side}.{kind}[{i}]"),
                        format!("\"{e}\""),
                        why,
                    );
                }
            }
        }
    }
    let connects = !b.planner_host.connect.is_empty() || !b.arm_host.connect.is_empty();
    if !b.remote_arms.is_empty() && !connects {
        c.fail(
            "bridge.arm_host.connect",
            "[]",
            "must name the planner host's endpoint (or bridge.planner_host.connect the arm host's) when bridge.remote_arms is not empty",
        );
    }
    c.range(
        "bridge.link_timeout_s",
        b.link_timeout_s,
        0.05,
        60.0,
        false,
        "s",
    );
}

/// A Zenoh TCP endpoint: `tcp/HOST:PORT`.
fn check_endpoint(endpoint: &str) -> Result<(), String> {
    let shape = "must be a Zenoh TCP endpoint tcp/HOST:PORT, e.g. \"tcp/10.0.0.1:7447\"";
    let Some(address) = endpoint.strip_prefix("tcp/") else {
        return Err(shape.to_string());
    };
    let Some((host, port)) = address.rsplit_once(':') else {
        return Err(shape.to_string());
    };
    match port.parse::<u16>() {
        Ok(p) if p > 0 && !host.is_empty() => Ok(()),
        _ => Err(shape.to_string()),
    }
}

fn check_physics_and_tasks(c: &mut Checker, config: &CellConfig) {
    let p = &config.physics;
    for (key, value) in [
        ("physics.table_friction", p.table_friction),
        ("physics.pin_friction", p.pin_friction),
        ("physics.part_friction", p.part_friction),
        ("physics.pad_friction", p.pad_friction),
    ] {
        c.range(key, value, 0.0, 5.0, false, "(a friction coefficient)");
    }
    c.range(
        "physics.part_density_kg_m3",
        p.part_density_kg_m3,
        10.0,
        30_000.0,
        false,
        "kg/m³",
    );
    c.range("physics.rate_hz", p.rate_hz, 100.0, 20_000.0, false, "Hz");
    c.count("physics.substeps", p.substeps, 1, 64);
    c.range(
        "physics.contact_frequency_hz",
        p.contact_frequency_hz,
        1.0,
        10_000.0,
        false,
        "Hz",
    );
    c.range(
        "physics.static_contact_frequency_hz",
        p.static_contact_frequency_hz,
        1.0,
        10_000.0,
        false,
        "Hz",
    );
    c.positive("physics.grasp_contact_m", p.grasp_contact_m, 0.005, "m");
    c.positive(
        "physics.hand_collision_force_n",
        p.hand_collision_force_n,
        10_000.0,
        "N",
    );
    c.positive("physics.rest_speed_m_s", p.rest_speed_m_s, 1.0, "m/s");
    c.positive(
        "physics.rest_angular_speed_rad_s",
        p.rest_angular_speed_rad_s,
        10.0,
        "rad/s",
    );
    c.positive("physics.rest_time_s", p.rest_time_s, 10.0, "s");
    c.positive("physics.settle_timeout_s", p.settle_timeout_s, 60.0, "s");
    for (i, v) in p.part_offset_m.iter().enumerate() {
        c.range(
            &format!("physics.part_offset_m[{i}]"),
            *v,
            -0.1,
            0.1,
            false,
            "m",
        );
    }
    c.range(
        "physics.table_offset_m",
        p.table_offset_m,
        -0.1,
        0.1,
        false,
        "m",
    );
    let t = &config.tasks;
    c.positive("tasks.goal_tolerance_mm", t.goal_tolerance_mm, 1000.0, "mm");
    c.positive(
        "tasks.goal_tolerance_deg",
        t.goal_tolerance_deg,
        180.0,
        "degrees",
    );
    c.count("tasks.retries", t.retries, 0, 10);
}
