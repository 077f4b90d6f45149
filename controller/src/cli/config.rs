//! `cell config check [FILE]` and `cell config default`.

use std::path::Path;

use anyhow::Context;
use cell_config::{Cell, CellSource, DEFAULT_CELL_TOML};

/// The embedded default cell file, comments included.
pub fn default_text() -> &'static str {
    DEFAULT_CELL_TOML
}

/// Validates the cell at `path` (the embedded default when `None`), including its robot
/// model, and returns a one-paragraph summary of what it describes.
pub fn check(path: Option<&Path>) -> anyhow::Result<String> {
    let cell = Cell::load(path)?;
    let robot = cell_robot::RobotModel::for_cell(&cell)
        .context("the cell is valid but its robot model is not")?;
    let c = &cell.config;
    if let Some(problem) = cell_robot::arms_in_each_others_way(c, &robot) {
        anyhow::bail!("{problem}");
    }
    let origin = match &cell.source {
        CellSource::Embedded => "the embedded default cell".to_string(),
        CellSource::File(file) => file.display().to_string(),
    };
    let arms: Vec<&str> = c.arms.iter().map(|a| a.name.as_str()).collect();
    Ok(format!(
        "ok: {origin} is a valid cell\n  arms: {} ({})\n  robot: {} with {} joints ({})\n  pin: {:.0} mm long, {:.1} mm radius at ({:.3}, {:.3}) m\n  planner: grasp density {}, {} yaw samples, μ = {}\n  executor: {} Hz\n  logging: {}",
        arms.len(),
        arms.join(", "),
        robot.name,
        robot.joints.len(),
        if c.robot.urdf == "builtin" {
            "builtin URDF"
        } else {
            c.robot.urdf.as_str()
        },
        c.pin.length_m * 1e3,
        c.pin.radius_m * 1e3,
        c.pin.position_m[0],
        c.pin.position_m[1],
        c.planner.grasp_density,
        c.planner.yaw_samples,
        c.planner.friction_mu,
        c.executor.rate_hz,
        match c.logging.sink.as_str() {
            "file" => format!("file {}", c.logging.path),
            "connect" => format!("connect {}", c.logging.url),
            other => other.to_string(),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_default_checks_out() {
        let summary = check(None).unwrap();
        assert!(
            summary.starts_with("ok: the embedded default cell"),
            "{summary}"
        );
        assert!(summary.contains("arm1"), "{summary}");
    }

    #[test]
    fn a_bad_file_fails_with_its_line() {
        let dir = std::env::temp_dir().join(format!("cell-check-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("bad.toml");
        std::fs::write(&file, "[executor]\nrate_hz = 0.5\n").unwrap();
        let message = format!("{:#}", check(Some(&file)).unwrap_err());
        assert!(message.contains("bad.toml:2"), "{message}");
        assert!(message.contains("executor.rate_hz"), "{message}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
