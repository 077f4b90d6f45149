//! Requests on the default cell, arranged as in the paper's experiments: the intermediate
//! spot (and, with the pin, the pin) 20 cm to the left of the part.

use super::*;
use crate::graph::PartPlan;

use crate::plan::test_cell as setup;

fn request(start: usize, goal: usize, support: SupportMode, x: f64, y: f64) -> PlanRequest {
    PlanRequest {
        start: TablePose {
            x_m: x,
            y_m: y,
            yaw_rad: 0.0,
            placement: start,
        },
        goal: TablePose {
            x_m: x,
            y_m: y,
            yaw_rad: 0.0,
            placement: goal,
        },
        support,
        planar_spot_xy: Some([x, y + 0.2]),
        start_kind: crate::placement::PlacementKind::Planar,
    }
}

fn outcome(
    part: &PartPlan,
    cell: &CellModel,
    request: &PlanRequest,
) -> Result<RegraspPlan, PlanFailure> {
    let pin = match request.support {
        SupportMode::Planar => None,
        _ => request.planar_spot_xy,
    };
    plan_sequence(
        part,
        cell,
        &cell.with_pin_at(pin),
        request,
        &mut Default::default(),
    )
}

/// Requests at the workspace centre with start/goal yaws on a 45° grid.
fn yaw_grid(part: &PartPlan, support: SupportMode) -> Vec<PlanRequest> {
    let mut out = Vec::new();
    for start in 0..part.planar.len() {
        for goal in 0..part.planar.len() {
            for ys in 0..8 {
                for yg in 0..8 {
                    let mut r = request(start, goal, support, 0.5, 0.0);
                    r.start.yaw_rad = ys as f64 * std::f64::consts::FRAC_PI_4;
                    r.goal.yaw_rad = yg as f64 * std::f64::consts::FRAC_PI_4;
                    out.push(r);
                }
            }
        }
    }
    out
}

#[test]
fn the_pin_serves_requests_the_table_alone_cannot() {
    // One seeded random request per corner of the paper's workspace grid (§IV-A).
    use rand::{Rng, SeedableRng};
    let (part, cell) = setup("l");
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let (mut planar_ok, mut pin_ok, mut rescued) = (0, 0, 0);
    for i in 0..=20 {
        for j in 0..=15 {
            let (x, y) = (0.2 + 0.04 * j as f64, -0.4 + 0.04 * i as f64);
            let n = part.planar.len();
            let mut r = request(
                rng.random_range(0..n),
                rng.random_range(0..n),
                SupportMode::Planar,
                x,
                y,
            );
            r.start.yaw_rad = rng.random_range(0.0..std::f64::consts::TAU);
            r.goal.yaw_rad = rng.random_range(0.0..std::f64::consts::TAU);
            let planar = outcome(&part, &cell, &r).is_ok();
            let pin = outcome(
                &part,
                &cell,
                &PlanRequest {
                    support: SupportMode::Pin,
                    ..r
                },
            )
            .is_ok();
            planar_ok += planar as usize;
            pin_ok += pin as usize;
            rescued += (!planar && pin) as usize;
        }
    }
    assert!(
        rescued > 0,
        "no request fails on the table and succeeds with the pin"
    );
    assert!(
        pin_ok > planar_ok,
        "pin {pin_ok} vs planar {planar_ok} of 336"
    );
}

#[test]
fn a_found_sequence_is_consistent() {
    let (part, cell) = setup("1t1p");
    let mut checked = 0;
    for r in yaw_grid(&part, SupportMode::Mixed).iter().step_by(7) {
        let Ok(plan) = outcome(&part, &cell, r) else {
            continue;
        };
        checked += 1;
        assert_eq!(plan.transfers.len(), plan.path.len() - 1);
        assert_eq!(plan.path[0].role, crate::graph::NodeRole::Start);
        assert_eq!(plan.path.last().unwrap().role, crate::graph::NodeRole::Goal);
        for (k, t) in plan.transfers.iter().enumerate() {
            // The grasp is usable in both placements it joins; every moment is within the
            // joint limits.
            for node in [&plan.path[k], &plan.path[k + 1]] {
                assert!(part.grasp_set(node.kind, node.placement).contains(t.grasp));
            }
            for q in [
                t.pick.retreat,
                t.pick.grasp,
                t.pick.lift,
                t.place.retreat,
                t.place.grasp,
                t.place.lift,
            ] {
                assert!(cell.robot.within_limits(&q, 0.0), "{q:?}");
            }
        }
    }
    assert!(checked > 10, "only {checked} plans found to check")
}

#[test]
fn a_missing_start_placement_is_an_invalid_request() {
    let (part, cell) = setup("l");
    let r = request(99, 0, SupportMode::Mixed, 0.5, 0.0);
    let e = outcome(&part, &cell, &r).unwrap_err();
    assert!(matches!(e, PlanFailure::InvalidRequest(_)), "{e}");
    assert!(
        e.to_string().contains("start placement 99 does not exist"),
        "{e}"
    );
}

#[test]
fn an_out_of_reach_start_is_reported_as_such() {
    let (part, cell) = setup("l");
    let mut r = request(0, 1, SupportMode::Mixed, 0.5, 0.0);
    r.start.x_m = 0.93;
    r.start.y_m = 0.55;
    assert_eq!(
        outcome(&part, &cell, &r).unwrap_err(),
        PlanFailure::StartUnreachable
    );
}

#[test]
fn pin_placements_stand_on_the_pin_of_the_world_they_are_checked_in() {
    // The experiments move the pin beside each trial; the graph must follow the world.
    let (part, cell) = setup("l");
    let world = cell.with_pin_at(Some([0.3, -0.2]));
    let r = request(0, 1, SupportMode::Pin, 0.3, -0.4);
    let graph = build_graph(&part, &cell, &world, &r).unwrap();
    let pins: Vec<_> = graph
        .nodes
        .iter()
        .filter(|n| n.kind == crate::placement::PlacementKind::Pin)
        .collect();
    assert_eq!(
        pins.len(),
        part.pin.len() * cell.params.yaw_samples as usize
    );
    for n in pins {
        assert_eq!([n.spot[0], n.spot[1]], [0.3, -0.2]);
    }
    let none = build_graph(&part, &cell, &cell.with_pin_at(None), &r).unwrap();
    assert_eq!(none.nodes.len(), 2, "no pin, no pin nodes");
}

/// The lid at grasp density `density`.
fn lid_at_density(density: u32) -> (PartPlan, CellModel) {
    let (_, cell) = setup("l");
    let config = cell_config::CellConfig::default();
    let mut settings = crate::graph::PartSettings::from_config(&config);
    settings.grasp.density = density;
    let part = PartPlan::compute("1t1p", &settings, &cell.gripper).unwrap();
    (part, cell)
}

#[test]
fn at_low_grasp_density_the_pin_rescues_the_lid_lying_body_down() {
    // The paper's Fig. 8: body-down, the lid can only be taken by its handle, and on the
    // table alone that placement shares no grasp with any other. With 4 rotations per jaw
    // axis (the paper sweeps 3 to 8) the handle grasps approach vertically or sideways only.
    let (part, cell) = lid_at_density(4);
    let body_down = 0;
    let up = part.planar[body_down].pose.rotation * nalgebra::Vector3::z();
    assert!(up.z > 1.0 - 1e-9, "placement 0 lies body-down: {up:?}");
    for other in 1..part.planar.len() {
        assert!(
            !part.planar_grasps[body_down].intersects(&part.planar_grasps[other]),
            "body-down shares a grasp with planar placement {other}"
        );
    }
    let mut rescued = 0;
    for other in 1..part.planar.len() {
        for (start, goal) in [(body_down, other), (other, body_down)] {
            for yaw in [0.0, 1.3, 2.9, 4.4] {
                let mut r = request(start, goal, SupportMode::Planar, 0.5, 0.0);
                r.start.yaw_rad = yaw;
                r.goal.yaw_rad = 0.7 * yaw;
                assert_eq!(
                    outcome(&part, &cell, &r).unwrap_err(),
                    PlanFailure::NoCommonGrasp,
                    "{start} -> {goal} at yaw {yaw} on the table alone"
                );
                let pin = PlanRequest {
                    support: SupportMode::Pin,
                    ..r
                };
                let plan = outcome(&part, &cell, &pin).expect("the pin connects body-down");
                assert!(plan.regrasps() >= 1);
                rescued += 1;
            }
        }
    }
    assert_eq!(rescued, 40);
}

#[test]
fn at_the_default_density_tilted_handle_grasps_connect_the_lid_on_the_table() {
    // Why the pin does not rescue the lid at density 8 in this model: grasps whose approach
    // leans 45° take the 20 mm bar both body-down and in the two tilted placements that
    // rest on the rim and the bar's end, so the table alone connects body-down.
    let (part, _) = lid_at_density(8);
    let mut shared = Vec::new();
    for other in 1..part.planar.len() {
        shared.extend(part.planar_grasps[0].intersection(&part.planar_grasps[other]));
    }
    assert!(!shared.is_empty());
    for g in shared {
        let grasp = &part.grasps[g];
        assert!(
            (grasp.width_m - 0.02).abs() < 1e-9,
            "across the bar: {grasp:?}"
        );
        assert!(grasp.center.z > 0.04, "on the bar: {grasp:?}");
        let tilt = grasp.approach.angle(&-nalgebra::Vector3::z()).to_degrees();
        assert!((tilt - 45.0).abs() < 1e-6, "approach tilted {tilt}°");
    }
}

#[test]
fn a_search_past_its_deadline_ends_with_timeout_and_one_within_it_plans() {
    let (part, cell) = setup("1t1p");
    let r = yaw_grid(&part, SupportMode::Planar)
        .into_iter()
        .find(|r| outcome(&part, &cell, r).is_ok())
        .expect("a plannable request");
    let mut late = Search {
        deadline: Some(std::time::Instant::now()),
        ..Search::default()
    };
    let got = plan_sequence(&part, &cell, &cell.with_pin_at(None), &r, &mut late);
    assert!(matches!(got, Err(PlanFailure::Timeout { .. })), "{got:?}");
    assert_eq!(late.moments.len(), 0, "nothing checked after the deadline");
    let mut roomy = Search {
        deadline: Some(std::time::Instant::now() + std::time::Duration::from_secs(60)),
        ..Search::default()
    };
    assert!(plan_sequence(&part, &cell, &cell.with_pin_at(None), &r, &mut roomy).is_ok());
}

/// A part resting in any of its planar placements is recognised in it, at the table pose
/// it was put at; a tilted one is recognised with its tilt.
#[test]
fn a_resting_part_is_found_in_its_planar_placement_at_its_table_pose() {
    for object in ["l", "1t1p"] {
        let (part, cell) = setup(object);
        let z = cell.fixtures.table_surface_z_m;
        for p in &part.planar {
            let (x, y, yaw) = (0.45, -0.12, 2.9);
            let world = PartPlan::world_pose(p, x, y, yaw, z);
            let fit = part.nearest_planar(&world, z).expect("a fit");
            assert_eq!(fit.placement, p.id, "{object}");
            assert!(
                fit.tilt_rad < 1e-6 && fit.height_error_m.abs() < 1e-9,
                "{fit:?}"
            );
            assert!((fit.x_m - x).abs() < 1e-9 && (fit.y_m - y).abs() < 1e-9);
            assert!((fit.yaw_rad - yaw).abs() < 1e-9, "{fit:?}");

            let tipped = nalgebra::Isometry3::rotation(nalgebra::Vector3::x() * 0.2);
            let fit = part.nearest_planar(&(world * p.pose.inverse() * tipped * p.pose), z);
            let fit = fit.expect("a fit");
            assert_eq!(fit.placement, p.id, "{object}");
            assert!((fit.tilt_rad - 0.2).abs() < 1e-9, "{fit:?}");
        }
    }
}

/// A part the cell left leaning on the pin is a start like any other: the sequence begins
/// in that pin placement, at the pin, and the motion picks it up there.
#[test]
fn a_request_can_start_from_a_pin_placement() {
    let (part, cell) = setup("l");
    let pin = cell.world.pin_xy_m().expect("the default cell has a pin");
    let mut planned = 0;
    for p in 0..part.pin.len() {
        let request = PlanRequest {
            start: TablePose {
                x_m: pin[0],
                y_m: pin[1],
                yaw_rad: 0.5,
                placement: p,
            },
            goal: TablePose {
                x_m: 0.5,
                y_m: 0.1,
                yaw_rad: 0.0,
                placement: 0,
            },
            support: SupportMode::Mixed,
            planar_spot_xy: None,
            start_kind: crate::placement::PlacementKind::Pin,
        };
        let Ok(plan) = plan_sequence(&part, &cell, &cell.world, &request, &mut Default::default())
        else {
            continue;
        };
        let first = &plan.path[0];
        assert_eq!(
            (first.kind, first.placement),
            (crate::placement::PlacementKind::Pin, p)
        );
        let expected = PartPlan::world_pose(
            &part.pin[p],
            pin[0],
            pin[1],
            0.5,
            cell.fixtures.table_surface_z_m,
        );
        assert!((first.world.translation.vector - expected.translation.vector).norm() < 1e-12);
        assert!(
            part.grasp_set(first.kind, p)
                .contains(plan.transfers[0].grasp)
        );
        crate::motion::generate_motion(&plan, &part, &cell, &cell.world, &cell.home)
            .expect("motion from the pin");
        planned += 1;
    }
    assert!(planned >= 1, "no pin placement of l starts a plan");
    // A pin placement the part does not have is named as such.
    let mut bad = request(0, 0, SupportMode::Mixed, 0.5, 0.0);
    bad.start_kind = crate::placement::PlacementKind::Pin;
    bad.start.placement = part.pin.len();
    let err = plan_sequence(&part, &cell, &cell.world, &bad, &mut Default::default()).unwrap_err();
    assert!(err.to_string().contains("has pin placements 0 …"), "{err}");
}
