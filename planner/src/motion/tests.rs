//! Produced trajectories stay within limits and are collision-free at 1 mm.

use super::*;
use crate::plan::{PlanRequest, SupportMode, TablePose, plan_sequence};

use crate::plan::test_cell as setup;

/// The blend tolerance the motion tests plan with (the default cell's is 0), so their
/// checks cover blended detours too.
pub(super) const TEST_BLEND_RAD: f64 = 0.05;

pub(super) fn motions(
    object: &str,
    support: SupportMode,
) -> (PartPlan, CellModel, Vec<MotionPlan>) {
    motions_in(object, support, |cell| {
        cell.params.blend_tolerance_rad = TEST_BLEND_RAD
    })
}

/// [`motions`] in the default cell changed by `change`.
pub(super) fn motions_in(
    object: &str,
    support: SupportMode,
    change: impl Fn(&mut CellModel),
) -> (PartPlan, CellModel, Vec<MotionPlan>) {
    let (part, mut cell) = setup(object);
    change(&mut cell);
    let mut out = Vec::new();
    let n = part.planar.len();
    for (start, goal, yaw) in [(0, n - 1, 0.0), (1 % n, 0, 0.8), (n - 1, 1 % n, -1.2)] {
        let request = PlanRequest {
            start: TablePose {
                x_m: 0.45,
                y_m: -0.1,
                yaw_rad: yaw,
                placement: start,
            },
            goal: TablePose {
                x_m: 0.55,
                y_m: 0.05,
                yaw_rad: 0.3,
                placement: goal,
            },
            support,
            planar_spot_xy: Some([0.6, -0.25]),
            start_kind: crate::placement::PlacementKind::Planar,
        };
        let Ok(plan) = plan_sequence(&part, &cell, &cell.world, &request, &mut Default::default())
        else {
            continue;
        };
        match generate_motion(&plan, &part, &cell, &cell.world, &cell.home) {
            Ok(motion) => out.push(motion),
            Err(e) => eprintln!("{object} {start}->{goal}: {e}"),
        }
    }
    (part, cell, out)
}

#[test]
fn trajectories_stay_within_joint_and_speed_limits() {
    for object in ["1t1p", "l"] {
        let (_, cell, found) = motions(object, SupportMode::Mixed);
        assert!(!found.is_empty(), "no motion for {object}");
        for motion in &found {
            let speed = cell.robot.velocity_limits();
            let waypoints = motion.waypoints();
            assert!(
                waypoints.windows(2).all(|w| w[1].time_s > w[0].time_s),
                "time not increasing"
            );
            for w in &waypoints {
                assert!(
                    cell.robot.within_limits(&w.positions, 1e-9),
                    "{:?}",
                    w.positions
                );
                for (i, (v, limit)) in w.velocities.iter().zip(&speed).enumerate() {
                    assert!(v.abs() <= limit + 1e-9, "J{} at {v} rad/s", i + 1);
                }
            }
            assert!((motion.duration_s() - waypoints.last().unwrap().time_s).abs() < 1e-9);
        }
    }
}

/// Every move of `motion` re-checked with `fine`'s step.
fn assert_collision_free(fine: &path::MoveBuilder, motion: &MotionPlan, object: &str) {
    for m in &motion.moves {
        // The path as checked, and the path as timed: the samples the executor follows
        // (a blended corner's spline, not only its knots).
        let timed: Vec<Joints> = m.waypoints.iter().map(|w| w.positions).collect();
        for (what, path) in [("path", &m.path), ("timed path", &timed)] {
            for pair in path.windows(2) {
                assert_eq!(
                    fine.check_segment_every_pair(&pair[0], &pair[1], &m.context),
                    None,
                    "{object}: {} move, its {what}",
                    m.kind.name()
                );
            }
        }
    }
}

#[test]
fn trajectories_are_collision_free_at_1mm() {
    for object in ["1t1p", "l"] {
        let (part, cell, found) = motions(object, SupportMode::Mixed);
        assert!(
            !found.is_empty(),
            "no motion for {object}: nothing re-checked"
        );
        let fine = path::MoveBuilder::new(&part.object.solid, &cell, &cell.world).with_step(0.001);
        for motion in &found {
            assert_collision_free(&fine, motion, object);
        }
    }
}

#[test]
fn the_gripper_closes_once_and_opens_per_transfer() {
    let found = motions("l", SupportMode::Mixed).2;
    assert!(!found.is_empty(), "no motion to inspect");
    for motion in found {
        let transfers = motion
            .moves
            .iter()
            .filter(|m| m.kind == MoveKind::Transfer)
            .count();
        let commands: Vec<GripperCommand> = motion
            .waypoints()
            .iter()
            .map(|w| w.gripper)
            .filter(|g| *g != GripperCommand::Keep)
            .collect();
        let closes = commands
            .iter()
            .filter(|g| **g == GripperCommand::Close)
            .count();
        assert_eq!(closes, transfers);
        // Open before each approach and at each release.
        assert_eq!(commands.len(), 3 * transfers, "{commands:?}");
    }
}

/// From planar placement 0 at (0.45, −0.1) to placement `goal` at (0.55, 0.05), 0.3 rad,
/// any support, intermediates at `spot` (default: the configured offset).
fn across_the_table(goal: usize, spot: Option<[f64; 2]>) -> PlanRequest {
    PlanRequest {
        start: TablePose {
            x_m: 0.45,
            y_m: -0.1,
            yaw_rad: 0.0,
            placement: 0,
        },
        goal: TablePose {
            x_m: 0.55,
            y_m: 0.05,
            yaw_rad: 0.3,
            placement: goal,
        },
        support: SupportMode::Mixed,
        planar_spot_xy: spot,
        start_kind: crate::placement::PlacementKind::Planar,
    }
}

/// Arm poses an aborted task can leave behind: the hand open around the part at the start,
/// in one of the start placement's grasps (the one the next plan takes, or another).
fn aborted_at_the_part(object: &str) -> (PartPlan, CellModel, RegraspPlan, Vec<Joints>) {
    let (part, cell) = setup(object);
    let request = across_the_table(part.planar.len() - 1, Some([0.6, -0.25]));
    let plan = plan_sequence(&part, &cell, &cell.world, &request, &mut Default::default())
        .expect("a plan");
    let start = &plan.path[0];
    let poses = part
        .grasp_set(start.kind, start.placement)
        .iter()
        .filter_map(|g| {
            crate::plan::moment(
                &cell,
                &cell.world,
                &part.object.solid,
                &start.world,
                &part.grasps[g],
            )
            .ok()
        })
        .map(|m| m.grasp)
        .collect();
    (part, cell, plan, poses)
}

#[test]
fn a_hand_left_at_the_part_backs_off_along_its_axis_and_the_motion_ends_at_home() {
    for object in ["l", "t", "1t1p"] {
        let (part, cell, plan, poses) = aborted_at_the_part(object);
        assert!(poses.len() > 3, "{object}: few grasp poses to start from");
        let fine = path::MoveBuilder::new(&part.object.solid, &cell, &cell.world).with_step(0.001);
        let mut backed_off = 0;
        let mut failed = 0;
        for q in &poses {
            let Ok(motion) = generate_motion(&plan, &part, &cell, &cell.world, q) else {
                failed += 1;
                continue;
            };
            let first = &motion.moves[0];
            assert_eq!(first.path[0], *q, "{object}: the motion starts elsewhere");
            let last = motion.moves.last().expect("moves").path.last().copied();
            if first.kind == MoveKind::Retreat {
                backed_off += 1;
                // Straight back: the flange keeps its orientation and moves along its z.
                let (a, b) = (
                    cell.robot.flange(q),
                    cell.robot.flange(&first.path[first.path.len() - 1]),
                );
                let step = a.inverse() * b;
                assert!(step.rotation.angle() < 1e-6, "{object}: the hand turned");
                let t = step.translation.vector;
                assert!(
                    t.x.hypot(t.y) < 1e-6 && t.z < -0.01,
                    "{object}: moved {t:?}"
                );
            }
            // Home at the end, wherever it started: never back next to a part.
            assert_eq!(last, Some(cell.home), "{object}: ended away from home");
            assert_collision_free(&fine, &motion, object);
        }
        eprintln!(
            "{object}: {} poses at the part, {backed_off} backed off, {failed} still blocked",
            poses.len()
        );
        assert!(backed_off > 0, "{object}: no pose needed backing off");
        if object != "1t1p" {
            assert_eq!(failed, 0, "{object}: a hand at the part could not get out");
        }
    }
}

/// A part held where an aborted task stopped (lifted mid-transfer, or pressed on the table
/// at a put-down) is put down in a stable placement, the hand opening once and going
/// home, every move collision-free at 1 mm.
#[test]
fn a_held_part_is_put_down_flat_and_the_arm_goes_home() {
    let (part, cell, found) = motions("l", SupportMode::Mixed);
    assert!(!found.is_empty(), "no motion for l");
    let fine = path::MoveBuilder::new(&part.object.solid, &cell, &cell.world).with_step(0.001);
    let mut tried = 0;
    for motion in &found {
        let held = held_at_ends(&cell, motion, &[MoveKind::Transfer, MoveKind::Place]);
        for (q, part_world) in held {
            tried += 1;
            let down = put_down(&part, &cell, &cell.world, &q, &part_world)
                .unwrap_or_else(|| panic!("no put-down from {q:?}"));
            let waypoints = down.motion.waypoints();
            let (first, last) = (
                waypoints[0].positions,
                waypoints[waypoints.len() - 1].positions,
            );
            assert!(
                (0..6).all(|j| (first[j] - q[j]).abs() < 1e-9),
                "starts at {first:?}"
            );
            assert!(
                (0..6).all(|j| (last[j] - cell.home[j]).abs() < 1e-9),
                "ends at {last:?}"
            );
            let opens = waypoints
                .iter()
                .filter(|w| w.gripper == GripperCommand::Open)
                .count();
            let closes = waypoints
                .iter()
                .filter(|w| w.gripper == GripperCommand::Close)
                .count();
            assert_eq!((opens, closes), (1, 0));
            assert_rests_as_said(&part, &cell, &down);
            assert_collision_free(&fine, &down.motion, "l put down");
        }
    }
    assert!(tried >= 2, "{tried} held poses tried");
}

/// The put-down's rest is exactly the placement it names: flat on the table, or leaning on
/// the pin at the pin's spot.
fn assert_rests_as_said(part: &PartPlan, cell: &CellModel, down: &PutDown) {
    let z = cell.fixtures.table_surface_z_m;
    let fit = match down.kind {
        crate::placement::PlacementKind::Planar => part.nearest_planar(&down.part_world, z),
        crate::placement::PlacementKind::Pin => {
            let pin = cell.world.pin_xy_m().expect("a pin to lean on");
            part.nearest_pin(&down.part_world, z, pin)
        }
    }
    .expect("a fit");
    assert_eq!(fit.placement, down.placement);
    assert!(
        fit.tilt_rad < 1e-9 && fit.height_error_m.abs() < 1e-9 && fit.pin_offset_m < 1e-9,
        "{fit:?}"
    );
}

/// A part held just above one of its pin placements (lifted from it) goes back onto the
/// pin: no planar spot is nearer in joint travel than the one it was lifted from.
#[test]
fn a_part_held_above_the_pin_is_leant_back_on_it() {
    let (part, cell) = setup("l");
    let pin = cell.world.pin_xy_m().expect("the default cell has a pin");
    let z = cell.fixtures.table_surface_z_m;
    let solid = &part.object.solid;
    let fine = path::MoveBuilder::new(solid, &cell, &cell.world).with_step(0.001);
    let mut tried = 0;
    'placements: for p in &part.pin {
        let at = PartPlan::world_pose(p, pin[0], pin[1], 0.3, z);
        for g in part
            .grasp_set(crate::placement::PlacementKind::Pin, p.id)
            .iter()
        {
            let grasp = &part.grasps[g];
            let Ok(m) = crate::plan::moment(&cell, &cell.world, solid, &at, grasp) else {
                continue;
            };
            let lifted = nalgebra::Translation3::new(0.0, 0.0, cell.params.lift_distance_m) * at;
            let down = put_down(&part, &cell, &cell.world, &m.lift, &lifted)
                .unwrap_or_else(|| panic!("no put-down above pin placement {}", p.id));
            assert_eq!(
                (down.kind, down.placement),
                (crate::placement::PlacementKind::Pin, p.id),
                "lifted from pin placement {}",
                p.id
            );
            assert_rests_as_said(&part, &cell, &down);
            assert_collision_free(&fine, &down.motion, "l leant back on the pin");
            tried += 1;
            if tried == 3 {
                break 'placements;
            }
            continue 'placements;
        }
    }
    assert!(tried >= 1, "no pin placement of l has a reachable grasp");
}

/// The planner of the default cell's first arm.
fn request_planner() -> crate::plan::RequestPlanner {
    let config = cell_config::CellConfig::default();
    let robot = cell_robot::RobotModel::builtin().expect("builtin robot");
    crate::plan::RequestPlanner::new(&config, robot, &config.arms[0])
}

/// Where the hand holds the part at the end of each move of `motion` of one of `kinds`
/// (a `Transfer` ends lifted above its put-down, a `Place` pressed on it): the joints and
/// the part's world pose.
fn held_at_ends(
    cell: &CellModel,
    motion: &MotionPlan,
    kinds: &[MoveKind],
) -> Vec<(Joints, Isometry3<f64>)> {
    motion
        .moves
        .iter()
        .filter(|m| kinds.contains(&m.kind))
        .filter_map(|m| {
            let PartState::Carried(in_flange) = m.context.part else {
                return None;
            };
            let q = *m.path.last()?;
            let flange = *cell.links_in_world(&q).get(cell.robot.flange_link());
            Some((q, flange * in_flange))
        })
        .collect()
}

/// A request planned from the hand begins with a place: from the joints the stop left, the
/// part is carried and put down with the grip it has (no close before the first release),
/// then the plan goes on from there to the goal and home, collision-free at 1 mm. Held
/// right above the goal, the plan is that one place.
#[test]
fn a_plan_from_the_hand_begins_with_a_place_and_reaches_the_goal() {
    let mut planner = request_planner();
    let request = across_the_table(2, None);
    let report = planner.plan("l", 1.0, &request, true).unwrap();
    let Some(Ok(motion)) = &report.motion else {
        panic!("no motion for the l: {:?}", report.reason());
    };
    let (_, cell) = setup("l");
    let part = report.part.clone();
    let fine = path::MoveBuilder::new(&part.object.solid, &cell, &cell.world).with_step(0.001);
    let held = held_at_ends(&cell, motion, &[MoveKind::Transfer]);
    assert!(!held.is_empty());
    let transfers = report.plan.as_ref().unwrap().transfers.len();
    for (k, (q, part_world)) in held.iter().enumerate() {
        let from_hand = planner
            .plan_held("l", 1.0, &request, q, part_world)
            .unwrap();
        assert!(from_hand.from_hand);
        let plan = from_hand
            .plan
            .as_ref()
            .unwrap_or_else(|e| panic!("held after transfer {k}: {e}"));
        let Some(Ok(m)) = &from_hand.motion else {
            panic!("no motion from the hand: {:?}", from_hand.reason());
        };
        let kinds: Vec<MoveKind> = m.moves.iter().map(|m| m.kind).collect();
        let release = kinds
            .iter()
            .position(|k| *k == MoveKind::Release)
            .expect("a release");
        assert!(
            kinds[..release]
                .iter()
                .all(|k| matches!(k, MoveKind::Lift | MoveKind::Transfer | MoveKind::Place)),
            "{kinds:?}"
        );
        assert_eq!(kinds[release - 1], MoveKind::Place, "{kinds:?}");
        let waypoints = m.waypoints();
        let (first, last) = (
            waypoints[0].positions,
            waypoints[waypoints.len() - 1].positions,
        );
        assert!((0..6).all(|j| (first[j] - q[j]).abs() < 1e-9), "{first:?}");
        assert!(
            (0..6).all(|j| (last[j] - cell.home[j]).abs() < 1e-9),
            "{last:?}"
        );
        let goal = plan.path.last().unwrap();
        assert_eq!(goal.role, crate::graph::NodeRole::Goal);
        assert_collision_free(&fine, m, "l from the hand");
        // Above the last put-down, which is the goal: one place and home.
        if k + 1 == transfers {
            assert_eq!(plan.path.len(), 1, "{:?}", plan.path);
            assert!(plan.transfers.is_empty());
        }
    }
}
