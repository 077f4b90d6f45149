//! The robot, the gripper (and its Robotiq device), the table, the pin and the
//! workspace.

use super::checker::Checker;
use crate::cell::CellConfig;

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

pub fn check_robot_and_gripper(c: &mut Checker, config: &CellConfig) {
    if config.robot.urdf.trim().is_empty() {
        c.fail(
            "robot.urdf",
            "\"\"",
            "must be \"builtin\" or a path to a URDF file",
        );
    }
    let robot = &config.robot;
    for (key, limits, hi, unit) in [
        (
            "acceleration_limits_rad_s2",
            &robot.acceleration_limits_rad_s2,
            200.0,
            "rad/s²",
        ),
        (
            "jerk_limits_rad_s3",
            &robot.jerk_limits_rad_s3,
            1e5,
            "rad/s³",
        ),
    ] {
        for (i, v) in limits.iter().enumerate() {
            c.positive(&format!("robot.{key}[{i}]"), *v, hi, unit);
        }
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

pub fn check_table_pin_workspace(c: &mut Checker, config: &CellConfig) {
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
