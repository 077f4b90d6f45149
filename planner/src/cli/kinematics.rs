//! `planner fk` and `planner ik`.

use anyhow::{Context, bail};
use cell_robot::{JOINT_COUNT, RobotModel};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde_json::json;

use crate::kinematics::{ArmKinematics, Joints};

/// Arguments of `planner ik`.
pub struct PoseCommand {
    pub pose: String,
    pub seed: Option<String>,
}

fn parse_numbers(
    text: &str,
    what: &str,
    expected: usize,
    format: &str,
) -> anyhow::Result<Vec<f64>> {
    let values: Vec<f64> = text
        .split(',')
        .map(|s| {
            let s = s.trim();
            s.parse::<f64>()
                .with_context(|| format!("{what}: `{s}` is not a number (expected {format})"))
        })
        .collect::<anyhow::Result<_>>()?;
    if values.len() != expected {
        bail!(
            "{what}: got {} values, expected {expected} ({format})",
            values.len()
        );
    }
    if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
        bail!("{what}: {bad} is not a finite number ({format})");
    }
    Ok(values)
}

/// Parses "q1,...,q6" (radians).
pub fn parse_joints(text: &str, what: &str) -> anyhow::Result<Joints> {
    let v = parse_numbers(
        text,
        what,
        JOINT_COUNT,
        "six joint values in radians, \"q1,q2,q3,q4,q5,q6\"",
    )?;
    Ok(std::array::from_fn(|i| v[i]))
}

/// Parses "x,y,z,qx,qy,qz,qw" (metres, unit quaternion).
pub fn parse_pose(text: &str, what: &str) -> anyhow::Result<Isometry3<f64>> {
    let format = "\"x,y,z,qx,qy,qz,qw\" in metres with a unit quaternion";
    let v = parse_numbers(text, what, 7, format)?;
    let q = Quaternion::new(v[6], v[3], v[4], v[5]);
    let norm = q.norm();
    if (norm - 1.0).abs() > 1e-3 {
        bail!(
            "{what}: the quaternion ({}, {}, {}, {}) has norm {norm:.6}; give a unit quaternion (norm 1 ± 0.001)",
            v[3],
            v[4],
            v[5],
            v[6]
        );
    }
    Ok(Isometry3::from_parts(
        Translation3::new(v[0], v[1], v[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

fn outside_limits(robot: &RobotModel, q: &Joints) -> Vec<String> {
    robot
        .joints
        .iter()
        .zip(q)
        .enumerate()
        .filter(|(_, (j, v))| **v < j.lower_rad || **v > j.upper_rad)
        .map(|(i, (j, v))| {
            format!(
                "J{} = {v} rad is outside [{:.4}, {:.4}]",
                i + 1,
                j.lower_rad,
                j.upper_rad
            )
        })
        .collect()
}

/// `planner fk`: the flange pose as JSON.
pub fn forward(robot: &RobotModel, joints: &str) -> anyhow::Result<String> {
    let q = parse_joints(joints, "--joints")?;
    for warning in outside_limits(robot, &q) {
        eprintln!("planner: warning: {warning}");
    }
    let flange = robot.flange(&q);
    let t = flange.translation.vector;
    let r = flange.rotation.quaternion();
    Ok(json!({
        "flange": {
            "translation_m": [t.x, t.y, t.z],
            "rotation_xyzw": [r.i, r.j, r.k, r.w],
        }
    })
    .to_string())
}

/// `planner ik`: every solution within limits (or the one nearest the seed) as JSON.
pub fn inverse(robot: &RobotModel, command: &PoseCommand) -> anyhow::Result<String> {
    let pose = parse_pose(&command.pose, "--pose")?;
    let kinematics = ArmKinematics::irb140(robot);
    let solutions = match &command.seed {
        Some(seed) => {
            let seed = parse_joints(seed, "--seed")?;
            let outside = outside_limits(robot, &seed);
            if !outside.is_empty() {
                bail!(
                    "--seed: {}; give joint values within the URDF's limits",
                    outside.join(", ")
                );
            }
            kinematics.nearest(&pose, &seed).into_iter().collect()
        }
        None => kinematics.solutions(&pose),
    };
    Ok(json!({ "solutions": solutions }).to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fk_prints_the_zero_pose() {
        let robot = RobotModel::builtin().unwrap();
        let out: serde_json::Value =
            serde_json::from_str(&forward(&robot, "0,0,0,0,0,0").unwrap()).unwrap();
        let t: Vec<f64> = serde_json::from_value(out["flange"]["translation_m"].clone()).unwrap();
        assert!(
            (t[0] - 0.515).abs() < 1e-12 && t[1].abs() < 1e-12 && (t[2] - 0.712).abs() < 1e-12,
            "{t:?}"
        );
    }

    #[test]
    fn ik_of_the_fk_output_contains_the_joints() {
        let robot = RobotModel::builtin().unwrap();
        let q = [0.5, 0.2, -0.3, 1.0, 0.7, -2.0];
        let fk: serde_json::Value =
            serde_json::from_str(&forward(&robot, &q.map(|v| v.to_string()).join(",")).unwrap())
                .unwrap();
        let mut pose: Vec<f64> =
            serde_json::from_value(fk["flange"]["translation_m"].clone()).unwrap();
        pose.extend(
            serde_json::from_value::<Vec<f64>>(fk["flange"]["rotation_xyzw"].clone()).unwrap(),
        );
        let text = pose
            .iter()
            .map(|v| format!("{v:.17}"))
            .collect::<Vec<_>>()
            .join(",");
        let ik: serde_json::Value = serde_json::from_str(
            &inverse(
                &robot,
                &PoseCommand {
                    pose: text,
                    seed: None,
                },
            )
            .unwrap(),
        )
        .unwrap();
        let solutions: Vec<Vec<f64>> = serde_json::from_value(ik["solutions"].clone()).unwrap();
        assert!(solutions.len() >= 8, "{solutions:?}");
        assert!(
            solutions
                .iter()
                .any(|s| s.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9))
        );
    }

    #[test]
    fn malformed_arguments_say_what_is_expected() {
        let robot = RobotModel::builtin().unwrap();
        let e = forward(&robot, "0,0,0").unwrap_err().to_string();
        assert!(e.contains("got 3 values, expected 6"), "{e}");
        let e = forward(&robot, "0,0,x,0,0,0").unwrap_err().to_string();
        assert!(e.contains("`x` is not a number"), "{e}");
        let e = inverse(
            &robot,
            &PoseCommand {
                pose: "0.5,0,0.5,0,0,0,2".into(),
                seed: None,
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("norm 2.000000"), "{e}");
    }
}
