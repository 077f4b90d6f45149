//! The solid's queries against shapes whose answer is known by construction.

use super::*;
use crate::geometry::BoxUnion;
use nalgebra::{Translation3, UnitQuaternion};

/// An L of three 30 mm cubes: cells (0,0,0), (1,0,0), (0,1,0).
fn l_shape() -> SolidMesh {
    let mesh = BoxUnion::from_cells(&[[0, 0, 0], [1, 0, 0], [0, 1, 0]], 0.03).boundary_mesh();
    SolidMesh::new(&mesh.vertices, &mesh.triangles).unwrap()
}

fn cube_at(x: f64, y: f64, z: f64, half: f64) -> Convex {
    Convex::Cuboid {
        pose: Isometry3::translation(x, y, z),
        half: Vector3::repeat(half),
    }
}

#[test]
fn points_inside_the_l_are_inside_and_its_notch_is_not() {
    let solid = l_shape();
    for p in [
        [0.015, 0.015, 0.015],
        [0.045, 0.015, 0.015],
        [0.015, 0.045, 0.015],
        [0.001, 0.059, 0.029],
    ] {
        assert!(solid.contains(&Point3::from(p)), "{p:?}");
    }
    // The notch (cell (1,1,0)) and points beyond the faces.
    for p in [
        [0.045, 0.045, 0.015],
        [0.015, 0.015, 0.031],
        [-0.001, 0.015, 0.015],
        [0.061, 0.015, 0.015],
    ] {
        assert!(!solid.contains(&Point3::from(p)), "{p:?}");
    }
}

#[test]
fn a_box_wholly_inside_or_crossing_meets_the_solid_and_one_in_the_notch_does_not() {
    let solid = l_shape();
    // Wholly inside: no triangle crossed, found by containment.
    assert!(solid.intersects(&cube_at(0.015, 0.015, 0.015, 0.005)));
    // Crossing the top face.
    assert!(solid.intersects(&cube_at(0.015, 0.015, 0.032, 0.005)));
    // In the notch, 1 mm from both inner faces: apart, and the bound says how far.
    let notch = cube_at(0.049, 0.049, 0.015, 0.018);
    assert!(!solid.intersects(&notch));
    let d = solid.distance(&notch, 1.0);
    assert!((d - 0.001).abs() < 1e-12, "{d}");
    // Turned 45° about z in the notch's corner: its corner reaches into the solid.
    let turned = Convex::Cuboid {
        pose: Isometry3::from_parts(
            Translation3::new(0.045, 0.045, 0.015),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_4),
        ),
        half: Vector3::new(0.03, 0.002, 0.005),
    };
    assert!(solid.intersects(&turned));
}

#[test]
fn a_solid_wholly_inside_a_box_meets_it() {
    let solid = l_shape();
    assert!(solid.intersects(&cube_at(0.03, 0.03, 0.015, 0.2)));
    assert_eq!(solid.distance(&cube_at(0.03, 0.03, 0.015, 0.2), 1.0), 0.0);
}

#[test]
fn cylinders_and_balls_meet_the_solid_where_they_reach_it() {
    let solid = l_shape();
    // parry's cylinders stand along y: one upright (along z) needs a quarter turn about x.
    let upright = |x: f64, y: f64, radius: f64| Convex::Cylinder {
        pose: Isometry3::from_parts(
            Translation3::new(x, y, 0.015),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        ),
        half_length: 0.01,
        radius,
    };
    // Axis in the notch at (0.045, 0.045): 15 mm from the inner faces, so a 14 mm radius
    // clears them and a 16 mm one does not.
    assert!(!solid.intersects(&upright(0.045, 0.045, 0.014)));
    assert!(solid.intersects(&upright(0.045, 0.045, 0.016)));
    let d = solid.distance(&upright(0.045, 0.045, 0.014), 1.0);
    assert!(d > 0.0 && d <= 0.001 + 1e-12, "{d}");
    let ball = |z: f64| Convex::Ball {
        center: Point3::new(0.015, 0.015, z),
        radius: 0.005,
    };
    assert!(!solid.intersects(&ball(0.036)));
    assert!(solid.intersects(&ball(0.034)));
    assert!(solid.intersects(&ball(0.015)));
}

#[test]
fn rays_stop_at_the_first_face_they_cross() {
    let solid = l_shape();
    let down = -Vector3::z();
    let hit = solid.cast_ray(&Point3::new(0.015, 0.015, 0.05), &down, 1.0);
    assert!((hit.unwrap() - 0.02).abs() < 1e-12, "{hit:?}");
    // From inside, the surface below.
    let inside = solid.cast_ray(&Point3::new(0.015, 0.015, 0.01), &down, 1.0);
    assert!((inside.unwrap() - 0.01).abs() < 1e-12, "{inside:?}");
    // Through the notch: nothing within reach.
    assert_eq!(
        solid.cast_ray(&Point3::new(0.045, 0.045, 0.05), &down, 1.0),
        None
    );
    // Too short to reach the face.
    assert_eq!(
        solid.cast_ray(&Point3::new(0.015, 0.015, 0.05), &down, 0.019),
        None
    );
}
