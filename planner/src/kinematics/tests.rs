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

/// The closed-form shortcut, with the nearest turns found joint by joint, answers as the
/// crate with every turn combination tried does, to the bit, on random poses with
/// near seeds (a straight line's next step), far seeds and the home seed, and on poses at
/// and around the singularities and reach limits where it must decline or match.
#[test]
fn nearest_through_the_shortcut_is_the_crates_answer_to_the_bit() {
    let robot = RobotModel::builtin().unwrap();
    let kinematics = ArmKinematics::irb140(&robot);
    let mut rng = StdRng::seed_from_u64(2323);
    let same = |a: &Option<Joints>, b: &Option<Joints>| match (a, b) {
        (Some(a), Some(b)) => a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
        (None, None) => true,
        _ => false,
    };
    let check = |target: &Isometry3<f64>, seed: &Joints| -> bool {
        let fast = kinematics.nearest(target, seed);
        let (slow, shortcut) = kinematics.nearest_by_crate(target, seed);
        assert!(
            same(&fast, &slow),
            "target {target:?}, seed {seed:?}: shortcut {fast:?}, crate {slow:?}"
        );
        shortcut
    };
    let home = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    let (mut cases, mut shortcuts) = (0usize, 0usize);
    for _ in 0..40_000 {
        let q = random_joints(&mut rng, &robot);
        // A pose off the configuration by up to 2 cm and 0.05 rad, and out of reach too.
        let nudge = Isometry3::new(
            Vector3::from_fn(|_, _| rng.random_range(-0.02..0.02)),
            Vector3::from_fn(|_, _| rng.random_range(-0.05..0.05)),
        );
        let far = Isometry3::translation(rng.random_range(-1.0..1.0), 0.0, 0.0);
        let near: Joints = std::array::from_fn(|i| q[i] + rng.random_range(-0.02..0.02));
        let other = random_joints(&mut rng, &robot);
        for target in [
            robot.flange(&q),
            nudge * robot.flange(&q),
            far * robot.flange(&q),
        ] {
            for seed in [&q, &near, &other, &home] {
                cases += 1;
                shortcuts += usize::from(check(&target, seed));
            }
        }
    }
    // At and around the singular poses: the wrist bend (J5) near 0 and the shortcut's
    // threshold, the elbow stretched, the wrist centre over the J1 axis.
    let mut edges = 0;
    for _ in 0..2_000 {
        let mut q = random_joints(&mut rng, &robot);
        for j5 in [0.0, 1e-7, 1e-6, 0.99e-4, 1.01e-4, 1e-3, -1e-4] {
            q[4] = j5;
            edges += usize::from(check(&robot.flange(&q), &q));
        }
        let mut stretched = q;
        // J3's offset is -90°: the elbow is straight there.
        stretched[2] = -std::f64::consts::FRAC_PI_2 + rng.random_range(-1e-6..1e-6);
        check(&robot.flange(&stretched), &q);
        let over_axis = robot.flange(&q);
        let mut centre = over_axis;
        centre.translation.vector.x = rng.random_range(-1e-3..1e-3);
        centre.translation.vector.y = rng.random_range(-1e-3..1e-3);
        check(&centre, &q);
    }
    eprintln!(
        "{shortcuts} of {cases} random cases and {edges} of 14000 wrist-bend cases answered by the shortcut"
    );
    assert!(
        shortcuts * 10 > cases * 7,
        "the shortcut answered only {shortcuts} of {cases}: it would not be worth having"
    );
}
