//! The world against facts a physics engine must get right at the cell's scale.

use cell_config::CellConfig;
use cell_robot::GripperModel;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::{JawCommand, PartShape, Scene, World, WorldSettings, placement_drift};

fn cell() -> CellConfig {
    CellConfig::default()
}

fn world(cell: &CellConfig) -> World {
    World::new(&Scene::of_cell(cell, [0.0; 3]), WorldSettings::cell(cell))
}

#[test]
fn a_part_resting_flat_stays_put_and_one_dropped_lands_on_the_table() {
    let cell = cell();
    let l = PartShape::load("l", 1.0).unwrap();
    let at = Isometry3::translation(0.5, -0.2, 0.0);
    let drift = placement_drift(
        &Scene::of_cell(&cell, [0.0; 3]),
        WorldSettings::cell(&cell),
        &l,
        &at,
        2.0,
    );
    assert!(drift.drift_mm < 0.05 && drift.drift_deg < 0.05, "{drift:?}");

    let mut w = world(&cell);
    w.place_part(&l, &Isometry3::translation(0.5, -0.2, 0.01));
    for _ in 0..1000 {
        w.step();
    }
    let rest = w.part_pose().unwrap();
    assert!(rest.translation.z.abs() < 2e-4, "{}", rest.translation.z);
    assert!((rest.translation.x - 0.5).abs() < 1e-3);
    let (v, _) = w.part_motion().unwrap();
    assert!(v < 1e-3, "{v}");
    // 5 cubes of 30 mm at 1050 kg/m³.
    let mass = w.part_mass_kg().unwrap();
    assert!(
        (mass - 5.0 * 0.03f64.powi(3) * 1050.0).abs() < 1e-4,
        "{mass}"
    );
}

#[test]
fn a_part_on_an_incline_steeper_than_its_friction_slides_and_a_shallower_one_holds() {
    // The table tilted by turning gravity: tan(25°) = 0.47 < 0.5 holds, tan(30°) = 0.58
    // slides (table 0.4 vs part 0.5: the contact takes 0.4 -> 21.8°).
    let cell = cell();
    let cube = PartShape::load("cross", 1.0).unwrap();
    let mut slid = Vec::new();
    for deg in [15.0f64, 30.0] {
        let mut w = world(&cell);
        let g = 9.81;
        w.physics.gravity = rapier3d::prelude::Vector::new(
            (g * deg.to_radians().sin()) as f32,
            0.0,
            (-g * deg.to_radians().cos()) as f32,
        );
        w.place_part(&cube, &Isometry3::translation(0.5, 0.0, 0.0));
        for _ in 0..1000 {
            w.step();
        }
        slid.push((w.part_pose().unwrap().translation.x - 0.5) * 1e3);
    }
    assert!(slid[0].abs() < 0.1, "held at 15°: moved {} mm", slid[0]);
    assert!(slid[1] > 50.0, "slid at 30°: moved only {} mm", slid[1]);
}

/// A hand above a 30 mm-wide part standing at the origin's x: the flange pose whose grasp
/// centre is `offset` from the part's middle cube centre, approach pointing down.
fn flange_over(cell: &CellConfig, part_centre: Vector3<f64>, offset: f64) -> Isometry3<f64> {
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let tcp = Isometry3::from_parts(
        Translation3::from(part_centre + Vector3::new(offset, 0.0, 0.0)),
        down,
    );
    tcp * Isometry3::translation(0.0, 0.0, -cell.gripper.tcp_offset_m)
}

fn run(w: &mut World, flange: &Isometry3<f64>, jaw: JawCommand, steps: usize) {
    for _ in 0..steps {
        w.step_hand(flange, jaw);
    }
}

const OPEN: JawCommand = JawCommand {
    width_m: 0.085,
    close: false,
    driven: false,
};
const CLOSE: JawCommand = JawCommand {
    width_m: 0.03,
    close: true,
    driven: false,
};

/// The default cell's world with the hand in it and a `cross` resting with its top cube
/// centred at (0.545, 0, 0.075); the cross's pose.
fn hand_over_a_cross(cell: &CellConfig) -> (World, Isometry3<f64>) {
    let mut w = world(cell);
    w.add_hand(GripperModel::new(cell.gripper.clone()));
    let cross = PartShape::load("cross", 1.0).unwrap();
    let at = Isometry3::translation(0.5, -0.045, 0.0);
    w.place_part(&cross, &at);
    (w, at)
}

#[test]
fn pads_that_touch_the_part_grasp_it_lift_it_and_drop_it_when_they_open() {
    let cell = cell();
    // The `cross`'s top cube is 30 mm wide; grasped 20 mm from its top, the pads (37.5 mm
    // tall) stay clear of the 90 mm-wide middle layer below it.
    let (mut w, _) = hand_over_a_cross(&cell);
    let centre = Vector3::new(0.545, 0.0, 0.08);
    let grasp = flange_over(&cell, centre, 0.0);
    run(&mut w, &grasp, OPEN, 50);
    run(&mut w, &grasp, CLOSE, 800);
    assert!(w.part_held(), "not grasped; jaw {}", w.jaw_width_m());
    assert!((w.jaw_width_m() - 0.03).abs() < 1e-3, "{}", w.jaw_width_m());
    let lifted = Isometry3::translation(0.0, 0.0, 0.05) * grasp;
    for k in 1..=500 {
        let at = grasp.lerp_slerp(&lifted, f64::from(k) / 500.0);
        w.step_hand(&at, CLOSE);
    }
    let up = w.part_pose().unwrap();
    assert!(
        (up.translation.z - 0.05).abs() < 1e-3,
        "{}",
        up.translation.z
    );
    run(&mut w, &lifted, OPEN, 1500);
    assert!(!w.part_held());
    let down = w.part_pose().unwrap();
    assert!(down.translation.z.abs() < 1e-3, "{}", down.translation.z);
}

#[test]
fn jaws_closing_beside_the_part_close_on_nothing_and_leave_it() {
    let cell = cell();
    let (mut w, at) = hand_over_a_cross(&cell);
    // 60 mm off along x: the pads close in the air beside the part.
    let grasp = flange_over(&cell, Vector3::new(0.545, 0.0, 0.08), 0.06);
    run(&mut w, &grasp, OPEN, 50);
    run(&mut w, &grasp, CLOSE, 1000);
    assert!(!w.part_held());
    assert!(w.jaw_width_m() < 1e-6, "{}", w.jaw_width_m());
    let still = w.part_pose().unwrap();
    assert!((still.translation.vector - at.translation.vector).norm() < 1e-4);
}

/// The hand coming down from 50 mm above `grasp` to it over 0.5 s, jaws at `width_m`.
fn descend(w: &mut World, grasp: &Isometry3<f64>, width_m: f64) {
    let open = JawCommand {
        width_m,
        close: false,
        driven: false,
    };
    let above = Isometry3::translation(0.0, 0.0, 0.05) * grasp;
    run(w, &above, open, 300);
    for k in 1..=500 {
        w.step_hand(&above.lerp_slerp(grasp, f64::from(k) / 500.0), open);
    }
}

#[test]
fn a_finger_landing_on_the_part_stops_the_hand_and_leaves_the_part_where_it_was() {
    let cell = cell();
    // The cross's 30 mm top cube with the jaws 34 mm open, the hand 20 mm off along the
    // closing axis (world y): the -y finger comes down on the cube.
    let (mut w, at) = hand_over_a_cross(&cell);
    let off = Isometry3::translation(0.0, 0.02, 0.0)
        * flange_over(&cell, Vector3::new(0.545, 0.0, 0.08), 0.0);
    descend(&mut w, &off, 0.034);
    assert_eq!(w.hand_collisions(), 1);
    let still = w.part_pose().unwrap();
    let moved = (still.translation.vector - at.translation.vector).norm();
    assert!(moved < 2e-4, "the part moved {moved} m");
    // The hand stayed where it stopped: 50 more steps told to go lower do not press on.
    let lower = Isometry3::translation(0.0, 0.0, -0.01) * off;
    run(&mut w, &lower, OPEN, 50);
    assert_eq!(w.hand_collisions(), 1);
    let still = w.part_pose().unwrap();
    assert!((still.translation.vector - at.translation.vector).norm() < 2e-4);

    // Centred, the same descent goes past the cube untouched and the grasp holds.
    let (mut w, _) = hand_over_a_cross(&cell);
    let grasp = flange_over(&cell, Vector3::new(0.545, 0.0, 0.08), 0.0);
    descend(&mut w, &grasp, 0.034);
    run(&mut w, &grasp, CLOSE, 800);
    assert_eq!(w.hand_collisions(), 0);
    assert!(w.part_held());
}

#[test]
fn jaws_closing_off_centre_push_the_part_across_the_table_without_a_collision() {
    let cell = cell();
    // Wide open and 8 mm off along the closing axis: one pad reaches the cube first and
    // slides the cross until the other touches. A push, not a crash.
    let (mut w, at) = hand_over_a_cross(&cell);
    let off = Isometry3::translation(0.0, 0.008, 0.0)
        * flange_over(&cell, Vector3::new(0.545, 0.0, 0.08), 0.0);
    descend(&mut w, &off, 0.085);
    run(&mut w, &off, CLOSE, 1500);
    assert_eq!(w.hand_collisions(), 0);
    assert!(w.part_held(), "jaw {}", w.jaw_width_m());
    let pushed = w.part_pose().unwrap().translation.y - at.translation.y;
    // Towards the hand's centre (not the whole 8 mm: the cross turns a little as it goes).
    assert!(pushed > 0.003 && pushed < 0.01, "pushed {pushed} m");
}

#[test]
fn a_part_set_down_inside_the_hand_passes_through_it_until_the_hand_is_clear() {
    let cell = cell();
    // The hand stands closed where the next part is set, as an arm left at the last
    // task's grasp: the part appears around the jaws, the hand lifts away, nothing is
    // pushed. Then a finger coming down on it is a collision again.
    let mut w = world(&cell);
    w.add_hand(GripperModel::new(cell.gripper.clone()));
    let grasp = flange_over(&cell, Vector3::new(0.545, 0.0, 0.08), 0.0);
    run(&mut w, &grasp, CLOSE, 200);
    let cross = PartShape::load("cross", 1.0).unwrap();
    let at = Isometry3::translation(0.5, -0.045, 0.0);
    w.place_part(&cross, &at);
    let above = Isometry3::translation(0.0, 0.0, 0.06) * grasp;
    for k in 1..=300 {
        w.step_hand(&grasp.lerp_slerp(&above, f64::from(k) / 300.0), CLOSE);
    }
    run(&mut w, &above, OPEN, 300);
    assert_eq!(w.hand_collisions(), 0);
    let still = w.part_pose().unwrap();
    assert!((still.translation.vector - at.translation.vector).norm() < 2e-4);
    let off = Isometry3::translation(0.0, 0.02, 0.0) * grasp;
    descend(&mut w, &off, 0.034);
    assert_eq!(w.hand_collisions(), 1);
}

#[test]
fn a_part_set_between_jaws_closed_on_the_last_one_is_not_squeezed() {
    let cell = cell();
    // The last task's part held at its grasp, then a new task's part set in its place:
    // the jaws stay where the old part stopped them until they are told to open.
    let (mut w, at) = hand_over_a_cross(&cell);
    let grasp = flange_over(&cell, Vector3::new(0.545, 0.0, 0.08), 0.0);
    run(&mut w, &grasp, OPEN, 50);
    run(&mut w, &grasp, CLOSE, 800);
    assert!(w.part_held());
    let width = w.jaw_width_m();
    w.place_part(&PartShape::load("cross", 1.0).unwrap(), &at);
    run(&mut w, &grasp, CLOSE, 500);
    assert_eq!(w.hand_collisions(), 0);
    assert!(!w.part_held());
    assert_eq!(w.jaw_width_m(), width);
    let still = w.part_pose().unwrap();
    assert!((still.translation.vector - at.translation.vector).norm() < 2e-4);
    run(&mut w, &grasp, OPEN, 300);
    assert!(w.jaw_width_m() > width);
}
