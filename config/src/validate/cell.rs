//! The cell's arms, the bridge between hosts, the physics and the tasks' rules.

use super::checker::Checker;
use crate::cell::CellConfig;

/// Longest arm name; it must fit the fixed-size name fields of the IPC messages.
pub const MAX_ARM_NAME_LEN: usize = 32;

pub fn check_arms(c: &mut Checker, config: &CellConfig) {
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

pub fn check_bridge(c: &mut Checker, config: &CellConfig) {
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
    let security = &b.security;
    let scheme = match security.mode.as_str() {
        "mtls" => Some("tls"),
        "none" => Some("tcp"),
        _ => {
            c.fail(
                "bridge.security.mode",
                format!("\"{}\"", security.mode),
                "must be \"mtls\" (certificates of the cell's CA, `cell certs init`) or \"none\" (plain TCP: anyone who reaches the port can drive the arms)",
            );
            None
        }
    };
    if security.certs.trim().is_empty() {
        c.fail(
            "bridge.security.certs",
            "\"\"",
            "must name the folder `cell certs init` wrote (e.g. \"certs\")",
        );
    }
    for (side, endpoints) in [("planner_host", &b.planner_host), ("arm_host", &b.arm_host)] {
        for (kind, list) in [
            ("listen", &endpoints.listen),
            ("connect", &endpoints.connect),
        ] {
            for (i, e) in list.iter().enumerate() {
                let checked = check_endpoint(e, scheme.unwrap_or("tls")).and_then(|host| {
                    if kind == "listen" && is_every_interface(host) {
                        Err("must name this host's own address (the one the other host connects to), not every interface".to_string())
                    } else {
                        Ok(())
                    }
                });
                if let Err(why) = checked {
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

/// A Zenoh endpoint of `scheme` (`tls` or `tcp`): `SCHEME/HOST:PORT`; its host.
fn check_endpoint<'a>(endpoint: &'a str, scheme: &str) -> Result<&'a str, String> {
    let shape = if scheme == "tls" {
        "must be a Zenoh TLS endpoint tls/HOST:PORT, e.g. \"tls/10.0.0.1:7447\" (with bridge.security.mode = \"mtls\"; plain tcp/ needs mode = \"none\")".to_string()
    } else {
        "must be a Zenoh TCP endpoint tcp/HOST:PORT, e.g. \"tcp/10.0.0.1:7447\" (with bridge.security.mode = \"none\")".to_string()
    };
    let Some(address) = endpoint
        .strip_prefix(scheme)
        .and_then(|rest| rest.strip_prefix('/'))
    else {
        return Err(shape);
    };
    let Some((host, port)) = address.rsplit_once(':') else {
        return Err(shape);
    };
    match port.parse::<u16>() {
        Ok(p) if p > 0 && !host.is_empty() => Ok(host),
        _ => Err(shape),
    }
}

/// `0.0.0.0`, `[::]` and the like: a listener on every interface.
fn is_every_interface(host: &str) -> bool {
    let bare = host.trim_start_matches('[').trim_end_matches(']');
    bare.parse::<std::net::IpAddr>()
        .is_ok_and(|ip| ip.is_unspecified())
}

pub fn check_physics_and_tasks(c: &mut Checker, config: &CellConfig) {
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
