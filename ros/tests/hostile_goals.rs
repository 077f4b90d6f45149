//! Whatever arrives as a FollowJointTrajectory goal (random bytes, a real goal with bytes
//! flipped, cut short, or a sequence that claims billions of elements) decodes to an error
//! or to a goal that the face checks into a motion or a refusal: never a panic, never an
//! allocation the size a length field claims. Seeded, so a failure repeats.

use cell_ros::follow::goal::{MAX_GOAL_S, motion};
use cell_ros::follow::msg::{Duration, Goal, JointTrajectory, JointTrajectoryPoint};
use cell_ros::msg::Header;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use ros2_client::builtin_interfaces::Time;
use ros2_client::dds::rustdds::RepresentationIdentifier;
use ros2_client::dds::rustdds::serialization::{
    deserialize_from_cdr_with_rep_id, to_writer_with_rep_id,
};

fn names() -> Vec<String> {
    (1..=6).map(|j| format!("joint_{j}")).collect()
}

fn valid_goal(rng: &mut StdRng) -> Goal {
    let points = (0..rng.random_range(1..6))
        .map(|k| JointTrajectoryPoint {
            positions: (0..6).map(|_| rng.random_range(-1.0..1.0)).collect(),
            velocities: Vec::new(),
            time_from_start: Duration::from_secs_f64(0.5 * (k + 1) as f64),
            ..Default::default()
        })
        .collect();
    Goal::of_trajectory(JointTrajectory {
        header: Header {
            stamp: Time::ZERO,
            frame_id: String::new(),
        },
        joint_names: names(),
        points,
    })
}

fn encoded(goal: &Goal) -> Vec<u8> {
    let mut bytes = Vec::new();
    to_writer_with_rep_id(&mut bytes, goal, RepresentationIdentifier::CDR_LE).unwrap();
    bytes
}

/// Decodes `bytes` as a goal and, if it decodes, checks it as the server does: `None` when
/// it does not decode, else whether the face made a motion of it.
fn take(bytes: &[u8]) -> Option<bool> {
    let (goal, _) =
        deserialize_from_cdr_with_rep_id::<Goal>(bytes, RepresentationIdentifier::CDR_LE).ok()?;
    let made = motion(&goal, &names(), &[0.0; 6]);
    if let Ok(m) = &made {
        // A motion made is bounded by what the face takes.
        let last = m.waypoints.last().unwrap().time_from_start_s;
        assert!(last <= MAX_GOAL_S && m.waypoints.len() <= 50 * MAX_GOAL_S as usize + 20_001);
        assert!(
            m.waypoints
                .iter()
                .all(|w| w.positions_rad.iter().all(|q| q.is_finite()))
        );
    }
    Some(made.is_ok())
}

#[test]
fn hostile_goals_are_refused_or_checked_never_a_panic() {
    let mut rng = StdRng::seed_from_u64(0x005e_ed0f_9047);
    let (mut undecoded, mut refused, mut made) = (0, 0, 0);
    for round in 0..4000 {
        let goal = valid_goal(&mut rng);
        let mut bytes = encoded(&goal);
        match round % 4 {
            // Random bytes.
            0 => {
                bytes = (0..rng.random_range(0..400))
                    .map(|_| rng.random())
                    .collect()
            }
            // A real goal, some bytes flipped.
            1 => {
                for _ in 0..rng.random_range(1..8) {
                    let at = rng.random_range(0..bytes.len());
                    bytes[at] = rng.random();
                }
            }
            // Cut short.
            2 => bytes.truncate(rng.random_range(0..bytes.len())),
            // A length field (any aligned u32) claiming a huge sequence or string.
            _ => {
                let at = 4 + 4 * rng.random_range(0..(bytes.len() - 8) / 4);
                let huge: u32 = rng.random_range(1 << 20..=u32::MAX);
                bytes[at..at + 4].copy_from_slice(&huge.to_le_bytes());
            }
        }
        match take(&bytes) {
            None => undecoded += 1,
            Some(false) => refused += 1,
            Some(true) => made += 1,
        }
    }
    // Each kind of outcome happened: the test exercised the decoder and the checks.
    assert!(
        undecoded > 1000 && refused > 100 && made > 100,
        "{undecoded} {refused} {made}"
    );
    // And a valid goal still decodes and makes a motion.
    let mut rng = StdRng::seed_from_u64(1);
    assert_eq!(take(&encoded(&valid_goal(&mut rng))), Some(true));
}

#[test]
fn hostile_move_goals_are_a_submission_or_a_refusal_never_a_panic() {
    use cell_ros::cell::msg::{MoveGoal, TablePose};
    use cell_ros::cell::submission;
    let valid = MoveGoal {
        name: "lid flip".into(),
        arm: String::new(),
        object: "1t1p".into(),
        scale: 1.0,
        has_from: true,
        from_pose: TablePose {
            x: 0.45,
            y: -0.1,
            yaw: 0.0,
            placement: 0,
        },
        to_pose: TablePose {
            x: 0.5,
            y: 0.05,
            yaw: 0.5,
            placement: 5,
        },
        support: "pin".into(),
    };
    let mut bytes = Vec::new();
    to_writer_with_rep_id(&mut bytes, &valid, RepresentationIdentifier::CDR_LE).unwrap();
    let mut rng = StdRng::seed_from_u64(0x3076_e9a1);
    let (mut undecoded, mut refused, mut taken) = (0, 0, 0);
    for round in 0..3000 {
        let mut b = bytes.clone();
        match round % 3 {
            0 => {
                for _ in 0..rng.random_range(1..6) {
                    let at = rng.random_range(0..b.len());
                    b[at] = rng.random();
                }
            }
            1 => b.truncate(rng.random_range(0..b.len())),
            _ => {
                let at = 4 + 4 * rng.random_range(0..(b.len() - 8) / 4);
                let huge: u32 = rng.random_range(1 << 20..=u32::MAX);
                b[at..at + 4].copy_from_slice(&huge.to_le_bytes());
            }
        }
        let Ok((goal, _)) =
            deserialize_from_cdr_with_rep_id::<MoveGoal>(&b, RepresentationIdentifier::CDR_LE)
        else {
            undecoded += 1;
            continue;
        };
        match submission("hostile", &goal) {
            Ok(s) => {
                assert!(s.validate().is_ok());
                taken += 1;
            }
            Err(why) => {
                assert!(!why.is_empty());
                refused += 1;
            }
        }
    }
    assert!(
        undecoded > 500 && refused > 10 && taken > 500,
        "{undecoded} {refused} {taken}"
    );
    assert!(submission("lid flip", &valid).is_ok());
}
