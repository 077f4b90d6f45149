//! `cell status`: the live state of each arm.

use std::path::Path;
use std::time::{Duration, Instant};

use cell_config::Cell;
use cell_ipc::services::{self, create_node};
use cell_ipc::{ExecutorMode, ServiceNames};

/// One line per arm: mode, joints, gripper, plan, loop timing, logger counts; "no state" for an arm whose
/// executor is not running.
pub fn status(config: Option<&Path>, root: &str) -> anyhow::Result<String> {
    let cell = Cell::load(config)?;
    let names = ServiceNames::new(root);
    let node = create_node("cell-status")?;
    let mut out = Vec::new();
    for arm in &cell.config.arms {
        let state = services::state_subscriber(&node, &names, &arm.name)?;
        let start = Instant::now();
        let mut sample = None;
        while sample.is_none() && start.elapsed() < Duration::from_millis(300) {
            sample = state.latest()?.map(|s| *s.payload());
            std::thread::sleep(Duration::from_millis(10));
        }
        let line = match sample {
            None => format!("{}: no state (is its executor running?)", arm.name),
            Some(s) => {
                let mode = match ExecutorMode::try_from(s.mode) {
                    Ok(ExecutorMode::Fault) => format!(
                        "Fault ({})",
                        cell_ipc::FailureReason::try_from(s.last_abort)
                            .map_or("unknown reason", |r| r.name())
                    ),
                    Ok(m) => m.name().to_string(),
                    Err(_) => "invalid".to_string(),
                };
                let t = &s.timing;
                let driver = if t.driver_malformed
                    + t.driver_foreign
                    + t.driver_missed
                    + t.driver_timeouts
                    > 0
                {
                    format!(
                        ", robot link: {} messages missed, {} ticks without one, {} malformed and {} foreign datagrams ignored",
                        t.driver_missed, t.driver_timeouts, t.driver_malformed, t.driver_foreign
                    )
                } else {
                    String::new()
                };
                let gripper = cell_gripper::robotiq::state_fault_text(s.gripper_fault)
                    .map_or_else(String::new, |t| format!(" ({t})"));
                let q: Vec<String> = s
                    .positions_rad
                    .iter()
                    .map(|v| format!("{:.3}", v))
                    .collect();
                format!(
                    "{}: {mode}, t = {:.1} s, joints [{}] rad, gripper {:.1} mm{}{gripper}, {}, plan {} segment {}, {} queued, speed {:.0} % (clock at {:.0} %{}), max jitter {:.0} µs, {} overruns, {} samples logged, {} dropped{driver}",
                    arm.name,
                    s.time_s,
                    q.join(", "),
                    s.gripper_width_m * 1e3,
                    if s.part_attached == 1 {
                        " holding the part"
                    } else {
                        ""
                    },
                    part_text(&s),
                    s.active_plan_id,
                    s.active_segment,
                    s.queued_segments,
                    s.speed_fraction * 100.0,
                    s.time_scale * 100.0,
                    if s.operator_hold == 1 {
                        ", held by the operator"
                    } else {
                        ""
                    },
                    s.timing.max_jitter_s * 1e6,
                    s.timing.overruns,
                    s.timing.log_samples,
                    s.timing.log_dropped
                )
            }
        };
        out.push(line);
        if cell.config.bridge.remote_arms.contains(&arm.name) {
            out.push(link_line(&node, &names, &arm.name)?);
        }
    }
    Ok(out.join("\n"))
}

/// What this host's bridge says of a remote arm's link: up or lost, losses, the
/// connections its TLS listener refused by reason, and peers of an unexpected name.
fn link_line(
    node: &iceoryx2::node::Node<services::Ipc>,
    names: &ServiceNames,
    arm: &str,
) -> anyhow::Result<String> {
    let link = services::link_subscriber(node, names, arm)?;
    let start = Instant::now();
    let mut sample = None;
    while sample.is_none() && start.elapsed() < Duration::from_millis(300) {
        sample = link.latest()?.map(|s| *s.payload());
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(match sample {
        None => format!("  {arm} link: no state (no bridge on this host serves it)"),
        Some(s) => format!(
            "  {arm} link: {}, {} losses, bridge pid {}, refused connections: {}, unexpected peers: {}",
            if s.up == 1 { "up" } else { "LOST" },
            s.losses,
            s.bridge_pid,
            cell_ipc::refusal_summary(&s.refused),
            s.unexpected_peers
        ),
    })
}

/// What the state says of the arm's part: "part `l` (scale 1) resting at [x, y, z] m",
/// held, moving, or "no part".
fn part_text(s: &cell_ipc::JointState) -> String {
    let status = cell_ipc::PartStatus::try_from(s.part_status);
    let Ok(status) = status.map(|p| p.name().to_lowercase()) else {
        return "part status unknown".to_string();
    };
    if status == "absent" {
        return "no part".to_string();
    }
    let [x, y, z] = s.part_pose.translation_m;
    format!(
        "part `{}` (scale {}) {status} at [{x:.3}, {y:.3}, {z:.3}] m",
        s.part_object.to_display(),
        s.part_scale
    )
}
