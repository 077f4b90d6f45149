//! The `[executor]` section (loop, tolerances, limits, driver, EGM) and `[logging]`.

use super::checker::Checker;
use crate::cell::CellConfig;

/// The `[executor]` and `[logging]` sections.
pub fn check_executor_and_logging(c: &mut Checker, config: &CellConfig) {
    check_executor_loop(c, config);
    check_driver(c, config);
    check_logging(c, config);
}

/// The `[executor]` loop, its tolerances and limits.
fn check_executor_loop(c: &mut Checker, config: &CellConfig) {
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
}

/// Which robot driver, and how it reaches an EGM controller.
fn check_driver(c: &mut Checker, config: &CellConfig) {
    let e = &config.executor;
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
}

/// The `[logging]` section.
fn check_logging(c: &mut Checker, config: &CellConfig) {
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
