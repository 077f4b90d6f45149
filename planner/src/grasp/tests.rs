//! Facts every grasp must satisfy, on every built-in object.

use cell_config::GripperConfig;
use cell_robot::GripperModel;

use super::*;
use crate::object::catalogue;

fn params(density: u32) -> GraspParameters {
    GraspParameters {
        density,
        sample_step_m: 0.01,
        edge_margin_m: 0.005,
        mu: 0.5,
        clearance_m: 0.002,
    }
}

#[test]
fn every_grasp_touches_opposite_faces_within_the_stroke_with_a_clear_hand() {
    let gripper = GripperModel::new(GripperConfig::default());
    for name in catalogue::NAMES {
        let object = ObjectModel::load(name, 1.0).unwrap();
        let grasps = plan_grasps(&object, &gripper, &params(8));
        assert!(!grasps.is_empty(), "{name} has no grasp");
        for g in &grasps {
            let ctx = format!("{name} grasp {}", g.id);
            for (k, (contact, face)) in g.contacts.iter().zip(g.faces).enumerate() {
                let f = &object.faces[face];
                assert!(
                    (f.normal.dot(&contact.coords) - f.offset).abs() < 1e-12,
                    "{ctx}: contact {k} off its face plane"
                );
                assert!(
                    f.triangles.iter().any(|&t| point_in_triangle(
                        &object.mesh.corners(t),
                        &f.normal,
                        contact
                    )),
                    "{ctx}: contact {k} outside its face"
                );
            }
            let (na, nb) = (
                object.faces[g.faces[0]].normal,
                object.faces[g.faces[1]].normal,
            );
            assert!(na.dot(&nb) < -0.5, "{ctx}: faces not opposite");
            assert!(
                g.width_m > 0.0 && g.width_m <= 0.085,
                "{ctx}: width {}",
                g.width_m
            );
            assert!(
                ((g.contacts[0] - g.contacts[1]).norm() - g.width_m).abs() < 1e-12,
                "{ctx}"
            );
            assert!(
                g.approach.dot(&g.jaw_axis).abs() < 1e-12,
                "{ctx}: approach not ⟂ jaw"
            );
            assert!(
                hand_is_clear(&object, &gripper, g, 0.002),
                "{ctx}: hand hits the part"
            );
        }
    }
}

#[test]
fn the_hand_check_rejects_a_hand_shifted_into_the_part() {
    let gripper = GripperModel::new(GripperConfig::default());
    let object = ObjectModel::load("l", 1.0).unwrap();
    let grasps = plan_grasps(&object, &gripper, &params(8));
    let g = &grasps[0];
    // Shifted half its width along the jaw axis, one pad sits inside the part.
    let pushed = Grasp {
        center: g.center - g.jaw_axis * (g.width_m / 2.0),
        ..g.clone()
    };
    assert!(hand_is_clear(&object, &gripper, g, 0.002));
    assert!(!hand_is_clear(&object, &gripper, &pushed, 0.002));
    // Pads that do not open wider than the part collide with it.
    assert!(!hand_is_clear(&object, &gripper, g, -0.001));
}

#[test]
fn higher_density_gives_more_grasps_on_every_object() {
    let gripper = GripperModel::new(GripperConfig::default());
    for name in catalogue::NAMES {
        let object = ObjectModel::load(name, 1.0).unwrap();
        let counts: Vec<usize> = (2..=8)
            .map(|n| plan_grasps(&object, &gripper, &params(n)).len())
            .collect();
        assert!(counts.windows(2).all(|w| w[1] > w[0]), "{name}: {counts:?}");
    }
}
