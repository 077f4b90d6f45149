use super::*;
use crate::follow::msg::{Duration, JointTrajectory, JointTrajectoryPoint, MultiDofTrajectory};
use crate::msg::Header;
use ros2_client::builtin_interfaces::Time;

fn names() -> Vec<String> {
    (1..=6).map(|j| format!("joint_{j}")).collect()
}

fn header() -> Header {
    Header {
        stamp: Time::ZERO,
        frame_id: String::new(),
    }
}

fn goal(joint_names: &[&str], points: Vec<(Vec<f64>, Vec<f64>, f64)>) -> Goal {
    Goal::of_trajectory(JointTrajectory {
        header: header(),
        joint_names: joint_names.iter().map(|n| n.to_string()).collect(),
        points: points
            .into_iter()
            .map(|(positions, velocities, t)| JointTrajectoryPoint {
                positions,
                velocities,
                time_from_start: Duration::from_secs_f64(t),
                ..Default::default()
            })
            .collect(),
    })
}

const SHUFFLED: [&str; 6] = [
    "joint_3", "joint_1", "joint_2", "joint_6", "joint_5", "joint_4",
];

#[test]
fn joints_in_any_order_are_put_in_the_arms_order() {
    // Goal columns: j3, j1, j2, j6, j5, j4.
    let g = goal(
        &SHUFFLED,
        vec![(vec![3.0, 1.0, 2.0, 6.0, 5.0, 4.0], vec![], 1.0)],
    );
    let m = motion(&g, &names(), &[0.0; 6]).unwrap();
    // The arm's own position first (the goal starts 1 s from now), then the point, with
    // knots between on the same cubic.
    assert_eq!(m.point_knots, [50]);
    assert_eq!(m.waypoints[0].positions_rad, [0.0; 6]);
    let end = m.waypoints[50];
    assert_eq!(end.positions_rad, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    assert_eq!(end.time_from_start_s, 1.0);
    // Both ends at rest where no velocities are given; halfway, halfway.
    assert_eq!(end.velocities_rad_s, [0.0; 6]);
    assert!((m.waypoints[25].positions_rad[2] - 1.5).abs() < 1e-12);
}

#[test]
fn wrong_joints_are_refused_as_invalid_joints_naming_them() {
    let mut bad = SHUFFLED;
    bad[5] = "joint_7";
    let r = motion(
        &goal(&bad, vec![(vec![0.0; 6], vec![], 1.0)]),
        &names(),
        &[0.0; 6],
    )
    .unwrap_err();
    assert_eq!(r.code, INVALID_JOINTS);
    assert!(r.text.contains("unknown here: joint_7"), "{}", r.text);
    assert!(r.text.contains("missing: joint_4"), "{}", r.text);
    let five = motion(
        &goal(&SHUFFLED[..5], vec![(vec![0.0; 5], vec![], 1.0)]),
        &names(),
        &[0.0; 6],
    )
    .unwrap_err();
    assert_eq!(five.code, INVALID_JOINTS);
    let mut multi = goal(&SHUFFLED, vec![(vec![0.0; 6], vec![], 1.0)]);
    multi.multi_dof_trajectory = MultiDofTrajectory {
        header: header(),
        joint_names: vec!["base".into()],
        points: Vec::new(),
    };
    assert_eq!(
        motion(&multi, &names(), &[0.0; 6]).unwrap_err().code,
        INVALID_JOINTS
    );
}

#[test]
fn times_must_increase_and_sizes_fit() {
    let same = goal(
        &SHUFFLED,
        vec![(vec![0.0; 6], vec![], 1.0), (vec![0.1; 6], vec![], 1.0)],
    );
    let r = motion(&same, &names(), &[0.0; 6]).unwrap_err();
    assert_eq!(r.code, INVALID_GOAL);
    assert!(r.text.contains("point 1"), "{}", r.text);
    let short = goal(&SHUFFLED, vec![(vec![0.0; 5], vec![], 1.0)]);
    assert!(
        motion(&short, &names(), &[0.0; 6])
            .unwrap_err()
            .text
            .contains("5 positions")
    );
    let nan = goal(
        &SHUFFLED,
        vec![(vec![0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0], vec![], 1.0)],
    );
    assert!(
        motion(&nan, &names(), &[0.0; 6])
            .unwrap_err()
            .text
            .contains("positions[1]")
    );
    let mixed = goal(
        &SHUFFLED,
        vec![
            (vec![0.0; 6], vec![0.0; 6], 1.0),
            (vec![0.1; 6], vec![], 2.0),
        ],
    );
    assert!(
        motion(&mixed, &names(), &[0.0; 6])
            .unwrap_err()
            .text
            .contains("some points")
    );
    assert_eq!(
        motion(&goal(&SHUFFLED, vec![]), &names(), &[0.0; 6])
            .unwrap_err()
            .code,
        INVALID_GOAL
    );
}

#[test]
fn a_first_point_at_zero_is_taken_as_it_is_for_the_executor_to_check() {
    let g = goal(
        &SHUFFLED,
        vec![(vec![0.5; 6], vec![], 0.0), (vec![0.6; 6], vec![], 1.0)],
    );
    let m = motion(&g, &names(), &[0.0; 6]).unwrap();
    assert_eq!(m.point_knots, [0, 50]);
    assert_eq!(m.waypoints[0].positions_rad, [0.5; 6]);
}

#[test]
fn computed_velocities_rest_at_turns_and_never_overshoot() {
    let times = [0.0, 1.0, 2.0, 3.0];
    let q = |a: f64| [a, -a, 0.0, 0.0, 0.0, 0.0];
    // Up, up further, back down: joint 1 turns at knot 2.
    let v = computed_velocities(&times, &[q(0.0), q(1.0), q(3.0), q(2.0)]);
    assert_eq!(v[0], [0.0; 6]);
    assert_eq!(v[3], [0.0; 6]);
    // Slopes 1 and 2 on either side of knot 1: their harmonic mean 4/3.
    assert!((v[1][0] - 4.0 / 3.0).abs() < 1e-12);
    assert!((v[1][1] + 4.0 / 3.0).abs() < 1e-12);
    assert_eq!(v[2][0], 0.0);
    // The cubic between knots 1 and 2 stays within them.
    let (h, p0, p1, m0, m1) = (1.0, 1.0, 3.0, v[1][0], v[2][0]);
    for k in 0..=100 {
        let s = k as f64 / 100.0;
        let x = (2.0 * s.powi(3) - 3.0 * s * s + 1.0) * p0
            + (s.powi(3) - 2.0 * s * s + s) * h * m0
            + (-2.0 * s.powi(3) + 3.0 * s * s) * p1
            + (s.powi(3) - s * s) * h * m1;
        assert!((p0 - 1e-12..=p1 + 1e-12).contains(&x), "{x} at {s}");
    }
}

#[test]
fn long_motions_are_split_into_segments_that_share_their_end_knots() {
    let knots: Vec<Waypoint> = (0..600)
        .map(|k| Waypoint {
            time_from_start_s: k as f64 * 0.01,
            positions_rad: [k as f64 * 1e-3; 6],
            ..Default::default()
        })
        .collect();
    let s = segments(42, &knots);
    assert_eq!(s.len(), 3);
    assert!(s.iter().all(|x| x.segment_count == 3 && x.plan_id == 42));
    assert_eq!(s[0].waypoint_count as usize, SEGMENT_CAPACITY);
    // The second starts at the knot the first ends on, timed from there.
    assert_eq!(
        s[1].waypoints[0].positions_rad,
        s[0].waypoints()[255].positions_rad
    );
    assert_eq!(s[1].waypoints[0].time_from_start_s, 0.0);
    let total: usize = s.iter().map(|x| x.waypoint_count as usize).sum();
    assert_eq!(total, 600 + 2);
    assert_eq!(segments(1, &knots[..1]).len(), 1);
}
