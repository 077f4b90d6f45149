//! Facts every reported placement must satisfy, checked on every built-in object.

use nalgebra::{Point2, Point3, Vector3};

use super::*;
use crate::geometry::polygon::{barycentric, signed_distance_to_convex_border};
use crate::geometry::surface_samples;
use crate::object::{ObjectModel, catalogue};

const TOL: f64 = 1e-9;
/// The paper's pin: a point contact on the axis at its length.
const PIN: PinParameters = PinParameters {
    length_m: 0.03,
    mu: 0.5,
    radius_m: 0.003,
    tip: cell_sim::PinTip::Point,
    choice: LeanChoice::Paper,
};

fn all_placements(name: &str) -> (ObjectModel, Vec<Placement>, Vec<Placement>) {
    let object = ObjectModel::load(name, 1.0).unwrap();
    let samples = surface_samples(&object.mesh, &object.faces, 0.005, 0.005);
    let planar = planar_placements(&object, 0.1);
    let pin = pin_placements(&object, &samples, &PIN);
    (object, planar, pin)
}

fn min_z(object: &ObjectModel, p: &Placement) -> f64 {
    object
        .mesh
        .vertices
        .iter()
        .map(|v| (p.pose * v).z)
        .fold(f64::INFINITY, f64::min)
}

/// The face of the part `point` (object frame) lies on, if any.
fn face_containing<'a>(
    object: &'a ObjectModel,
    point: &Point3<f64>,
) -> Option<&'a crate::geometry::Face> {
    object.faces.iter().find(|face| {
        face.triangles.iter().any(|&t| {
            let [a, b, c] = object.mesh.corners(t);
            let n = face.normal;
            if n.dot(&(point - a)).abs() > TOL {
                return false;
            }
            let helper = if n.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            let u = n.cross(&helper).normalize();
            let w = n.cross(&u);
            let flat = |p: &Point3<f64>| Point2::new(p.coords.dot(&u), p.coords.dot(&w));
            barycentric(&flat(point), &flat(&a), &flat(&b), &flat(&c))
                .iter()
                .all(|x| *x >= -TOL)
        })
    })
}

#[test]
fn every_pin_placement_satisfies_the_pin_constraints() {
    for name in catalogue::NAMES {
        let (object, _, pins) = all_placements(name);
        assert!(!pins.is_empty(), "{name} has no pin placement");
        for p in &pins {
            let (base, tip) = p.pin.unwrap();
            let ctx = format!("{name} pin placement {}", p.id);
            assert!(
                ((tip - base).norm() - PIN.length_m).abs() < TOL,
                "{ctx}: pin length"
            );
            assert!(
                (tip.x - base.x).abs() < TOL && (tip.y - base.y).abs() < TOL,
                "{ctx}: pin not vertical"
            );
            assert!(
                base.coords.norm() < TOL,
                "{ctx}: pin base not at the origin"
            );
            for e in &p.contacts[..2] {
                assert!(e.z.abs() < TOL, "{ctx}: edge end at z = {}", e.z);
            }
            assert!(min_z(&object, p) >= -TOL, "{ctx}: part below the table");
            let tip_in_object = p.pose.inverse() * tip;
            let face = face_containing(&object, &tip_in_object);
            assert!(face.is_some(), "{ctx}: tip not on the surface");
            // COM projection strictly inside triangle (e1, e2, base).
            let flat = |q: &Point3<f64>| Point2::new(q.x, q.y);
            let weights = barycentric(
                &flat(&p.com),
                &flat(&p.contacts[0]),
                &flat(&p.contacts[1]),
                &flat(&base),
            );
            assert!(
                weights.iter().all(|w| *w > 0.0),
                "{ctx}: COM outside the support triangle {weights:?}"
            );
            // Friction: the touched face's inward normal within atan(μ) of the pin axis.
            let face_normal = p.pose.rotation * face.unwrap().normal;
            let angle = (-face_normal).dot(&Vector3::z()).clamp(-1.0, 1.0).acos();
            assert!(
                angle <= PIN.mu.atan() + TOL,
                "{ctx}: friction angle {angle}"
            );
        }
    }
}

#[test]
fn every_planar_placement_rests_on_the_table_with_its_margin() {
    for name in catalogue::NAMES {
        let (object, planar, _) = all_placements(name);
        assert!(!planar.is_empty(), "{name} has no planar placement");
        for p in &planar {
            let ctx = format!("{name} planar placement {}", p.id);
            assert!(
                min_z(&object, p).abs() < TOL,
                "{ctx}: min z = {}",
                min_z(&object, p)
            );
            assert!(
                p.contacts.iter().all(|c| c.z.abs() < TOL),
                "{ctx}: contact off the table"
            );
            // COM above the origin, inside the support polygon with the stated margin.
            assert!(
                p.com.x.abs() < TOL && p.com.y.abs() < TOL,
                "{ctx}: COM not above the origin"
            );
            let mut polygon: Vec<Point2<f64>> =
                p.contacts.iter().map(|c| Point2::new(c.x, c.y)).collect();
            if crate::geometry::polygon::cross(&polygon[0], &polygon[1], &polygon[2]) < 0.0 {
                polygon.reverse();
            }
            let d = signed_distance_to_convex_border(&polygon, &Point2::origin());
            assert!(
                (d / p.com.z - p.stability_margin).abs() < 1e-9,
                "{ctx}: margin {d} / {} vs {}: {polygon:?}",
                p.com.z,
                p.stability_margin
            );
            assert!(
                p.stability_margin >= 0.1,
                "{ctx}: margin {}",
                p.stability_margin
            );
        }
    }
}

#[test]
fn the_pot_lid_has_one_body_down_and_four_tilted_planar_placements_and_more_on_the_pin() {
    let (_, planar, pins) = all_placements("1t1p");
    let up_in_table = |p: &Placement| p.pose.rotation * Vector3::z();
    let body_down = planar
        .iter()
        .filter(|p| (up_in_table(p) - Vector3::z()).norm() < TOL)
        .count();
    let upside_down = planar
        .iter()
        .filter(|p| (up_in_table(p) + Vector3::z()).norm() < TOL)
        .count();
    let tilted = planar.len() - body_down - upside_down;
    assert_eq!(body_down, 1, "{planar:#?}");
    assert_eq!(upside_down, 1);
    assert_eq!(tilted, 4);
    assert!(
        pins.len() > planar.len(),
        "{} pin vs {} planar",
        pins.len(),
        planar.len()
    );
}

#[test]
fn a_longer_pin_changes_the_placements() {
    let object = ObjectModel::load("l", 1.0).unwrap();
    let samples = surface_samples(&object.mesh, &object.faces, 0.005, 0.005);
    let short = pin_placements(&object, &samples, &PIN);
    let long = pin_placements(
        &object,
        &samples,
        &PinParameters {
            length_m: 0.06,
            ..PIN
        },
    );
    assert!(long.iter().all(|p| (p.pin.unwrap().1.z - 0.06).abs() < TOL));
    assert!(
        !long.is_empty(),
        "no placement on a 6 cm pin: the check above would be vacuous"
    );
    assert_ne!(short, long);
}

#[test]
fn placements_come_out_bit_for_bit_the_same_every_time() {
    // Seeded experiments need it: hash-set order once leaked into the surface samples.
    for name in ["l", "1t1p"] {
        let (_, planar_a, pin_a) = all_placements(name);
        let (_, planar_b, pin_b) = all_placements(name);
        let key = |p: &Placement| (p.pose.to_homogeneous(), p.contacts.clone());
        assert_eq!(
            planar_a.iter().map(key).collect::<Vec<_>>(),
            planar_b.iter().map(key).collect::<Vec<_>>()
        );
        assert_eq!(
            pin_a.iter().map(key).collect::<Vec<_>>(),
            pin_b.iter().map(key).collect::<Vec<_>>()
        );
    }
}

/// The planner's leans, built for the cell's flat 3 mm pin and kept by the physics check,
/// hold on that pin under both models; built for the paper's point contact, most of them
/// do not (the defect the pin's real tip fixed).
#[test]
fn emitted_placements_hold_in_physics_and_the_pin_tip_model_is_what_makes_them() {
    use crate::graph::{PartPlan, PartSettings};
    let config = cell_config::CellConfig::default();
    let models = PhysicsModels::of_cell(&config, config.planner.friction_mu);
    let gripper = cell_robot::GripperModel::new(config.gripper.clone());
    let (mut kept, mut found, mut point_held) = (0, 0, 0);
    for name in ["l", "3t2s", "t", "1t1p"] {
        let settings = PartSettings::from_config(&config);
        let part = PartPlan::compute(name, &settings, &gripper).unwrap();
        let shape = cell_sim::PartShape::load(name, 1.0).unwrap();
        let length = config.pin.length_m;
        for p in part.planar.iter().chain(&part.pin) {
            let check = check_placement(&models, &shape, p, length);
            assert!(
                check.planner_model.stable && check.cell.stable,
                "{name} {} {}: {check:?}",
                p.kind.name(),
                p.id
            );
            assert!(
                holds_when_disturbed(models.cell, &models, &shape, p, length),
                "{name} {} {} does not hold when nudged",
                p.kind.name(),
                p.id
            );
        }
        kept += part.pin.len();
        let samples = surface_samples(
            &part.object.mesh,
            &part.object.faces,
            config.planner.sample_step_m,
            config.planner.edge_margin_m,
        );
        let flat = pin_placements(&part.object, &samples, &settings.pin);
        found += flat.len();
        let point = pin_placements(&part.object, &samples, &PIN);
        point_held += point
            .iter()
            .filter(|p| check_placement(&models, &shape, p, length).cell.stable)
            .count();
    }
    // 15 + 16 + 16 + 14 found; the filter keeps a third of them (22 when measured), the
    // point model's leans mostly fail on the real pin even undisturbed.
    assert_eq!(found, 61);
    assert!(kept >= 18, "only {kept} of {found} kept");
    assert!(point_held <= 15, "{point_held} point-contact leans held");
}

#[test]
fn the_pin_collision_test_is_the_pins_body_not_its_axis() {
    // The cell's flat-tipped pin, 3 mm in radius: every lean the construction emits keeps
    // the pin's body clear of the part, and the same pin stood where the paper's point
    // contact has its axis (through the contact point) cuts into the part, though its axis
    // alone passes: the test sees the radius. (Not every time: a contact on the lower edge
    // of its face has nothing of the part below it within the radius.)
    let flat = PinParameters {
        tip: cell_sim::PinTip::Flat,
        ..PIN
    };
    let (mut leans, mut cut) = (0, 0);
    for name in catalogue::NAMES {
        let object = ObjectModel::load(name, 1.0).unwrap();
        let samples = surface_samples(&object.mesh, &object.faces, 0.005, 0.005);
        for p in pin_placements(&object, &samples, &flat) {
            let to_object = p.pose.inverse();
            let (base, top) = p.pin.unwrap();
            let (base, top) = (to_object * base, to_object * top);
            let up = (top - base).normalize();
            assert!(
                pin::pin_clear_of_part(&object, &flat, &up, &base, &top),
                "{name} {}",
                p.id
            );
            let contact = to_object * p.contacts[2];
            let through = contact - top;
            if !pin::pin_clear_of_part(&object, &flat, &up, &(base + through), &contact) {
                cut += 1;
            }
            assert!(
                pin::pin_clear_of_part(&object, &PIN, &up, &(base + through), &contact),
                "{name} {}: its axis alone cuts the part",
                p.id
            );
            leans += 1;
        }
    }
    assert!(leans > 100, "{leans}");
    // 119 of 137 here.
    assert!(cut * 5 >= leans * 4, "only {cut} of {leans} cut");
}

/// Choosing each edge's lean by its support margin instead of its height (`lean_choice =
/// "margin"`): more of them hold when nudged in the cell's physics, and the cross, none of
/// whose highest leans holds, gets leans that do (measured over the eight parts: 104 of 137
/// against 51).
#[test]
fn leans_chosen_by_margin_hold_where_the_highest_do_not() {
    use crate::graph::PartSettings;
    let config = cell_config::CellConfig::default();
    let models = PhysicsModels::of_cell(&config, config.planner.friction_mu);
    let settings = PartSettings::from_config(&config);
    let held = |name: &str, choice: LeanChoice| {
        let object = ObjectModel::load(name, 1.0).unwrap();
        let samples = surface_samples(
            &object.mesh,
            &object.faces,
            config.planner.sample_step_m,
            config.planner.edge_margin_m,
        );
        let pin = PinParameters {
            choice,
            ..settings.pin
        };
        let leans = pin_placements(&object, &samples, &pin);
        let shape = cell_sim::PartShape::load(name, 1.0).unwrap();
        (
            leans.len(),
            keep_robust(&models, &shape, leans, config.pin.length_m).len(),
        )
    };
    let (mut paper, mut margin) = (0, 0);
    for name in ["cross", "l", "t", "1t1p"] {
        let (found_paper, kept_paper) = held(name, LeanChoice::Paper);
        let (found_margin, kept_margin) = held(name, LeanChoice::Margin);
        // One lean per hull edge either way: only which one differs.
        assert_eq!(found_paper, found_margin, "{name}");
        if name == "cross" {
            assert_eq!(kept_paper, 0, "the cross's highest leans should all fall");
            assert!(
                kept_margin > 0,
                "no lean of the cross chosen by margin holds"
            );
        }
        paper += kept_paper;
        margin += kept_margin;
    }
    assert!(
        margin >= 2 * paper,
        "{margin} leans by margin hold, {paper} by height"
    );
}
