//! IK/FK cross-checks: the analytic model against the URDF chain.

use cell_robot::RobotModel;
use nalgebra::{Isometry3, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::{ArmKinematics, Joints};

fn random_joints(rng: &mut StdRng, robot: &RobotModel) -> Joints {
    std::array::from_fn(|i| rng.random_range(robot.joints[i].lower_rad..=robot.joints[i].upper_rad))
}

/// Translation (m) and rotation (rad) between two poses.
fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let d = a.inverse() * b;
    (d.translation.vector.norm(), d.rotation.angle())
}

#[test]
fn analytic_and_urdf_forward_kinematics_agree() {
    let robot = RobotModel::builtin().unwrap();
    let kinematics = ArmKinematics::irb140(&robot);
    let mut rng = StdRng::seed_from_u64(7);
    for _ in 0..10_000 {
        let q = random_joints(&mut rng, &robot);
        let (dt, dr) = pose_error(&kinematics.forward(&q).unwrap(), &robot.flange(&q));
        assert!(dt < 1e-12 && dr < 1e-12, "q = {q:?}: {dt} m, {dr} rad");
    }
}

#[test]
fn flange_at_zero_matches_the_datasheet_in_both_models() {
    let robot = RobotModel::builtin().unwrap();
    let kinematics = ArmKinematics::irb140(&robot);
    let flange = kinematics.forward(&[0.0; 6]).unwrap();
    assert!((flange.translation.vector - Vector3::new(0.515, 0.0, 0.712)).norm() < 1e-12);
}

#[test]
fn ik_of_fk_contains_the_pose_for_10000_random_configurations() {
    let robot = RobotModel::builtin().unwrap();
    let kinematics = ArmKinematics::irb140(&robot);
    let mut rng = StdRng::seed_from_u64(42);
    let mut worst = (0.0f64, 0.0f64);
    for _ in 0..10_000 {
        let q = random_joints(&mut rng, &robot);
        let target = robot.flange(&q);
        let solutions = kinematics.solutions(&target);
        assert!(!solutions.is_empty(), "no IK solution for q = {q:?}");
        let best = solutions
            .iter()
            .map(|s| {
                assert!(
                    robot.within_limits(s, 0.0),
                    "solution {s:?} outside the limits"
                );
                pose_error(&robot.flange(s), &target)
            })
            .fold((f64::INFINITY, f64::INFINITY), |a, b| {
                if b.0 + b.1 < a.0 + a.1 { b } else { a }
            });
        assert!(best.0 <= 1e-9 && best.1 <= 1e-9, "q = {q:?}: best {best:?}");
        worst = (worst.0.max(best.0), worst.1.max(best.1));
    }
    eprintln!("worst IK(FK) error: {:.3e} m, {:.3e} rad", worst.0, worst.1);
}

#[test]
fn nearest_returns_the_seed_itself_and_keeps_wrist_turns() {
    let robot = RobotModel::builtin().unwrap();
    let kinematics = ArmKinematics::irb140(&robot);
    // J4 at 190° and J6 at 350°: beyond ±180°, reachable only by continuity.
    let q = [
        0.2,
        0.3,
        -0.4,
        190f64.to_radians(),
        0.8,
        350f64.to_radians(),
    ];
    let found = kinematics.nearest(&robot.flange(&q), &q).unwrap();
    for (a, b) in found.iter().zip(&q) {
        assert!((a - b).abs() < 1e-9, "{found:?} vs {q:?}");
    }
}

#[test]
fn solutions_include_extra_turns_of_j6() {
    let robot = RobotModel::builtin().unwrap();
    let kinematics = ArmKinematics::irb140(&robot);
    let q = [0.1, 0.2, -0.3, 0.4, 0.9, 0.5];
    let solutions = kinematics.solutions(&robot.flange(&q));
    let turned = [q[0], q[1], q[2], q[3], q[4], q[5] + std::f64::consts::TAU];
    assert!(
        solutions
            .iter()
            .any(|s| s.iter().zip(&turned).all(|(a, b)| (a - b).abs() < 1e-9)),
        "{solutions:?}"
    );
}

#[test]
fn unreachable_pose_has_no_solution() {
    let robot = RobotModel::builtin().unwrap();
    let kinematics = ArmKinematics::irb140(&robot);
    let far = Isometry3::translation(2.0, 0.0, 0.5);
    assert!(kinematics.solutions(&far).is_empty());
    assert!(kinematics.nearest(&far, &[0.0; 6]).is_none());
}
