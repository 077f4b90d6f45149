//! Parallel-jaw grasps of the Robotiq 2F-85 on a part (paper §III-A.3, DESIGN §6.4).
//!
//! - [`plan_grasps`]: every grasp of the part alone, in the object frame: contact pairs on
//!   opposite faces whose normals are anti-parallel within the friction cone, the contact
//!   centre sampled on the faces' overlap, the hand rotated about the jaw axis in
//!   `density` directions, and the hand's box model clear of the part.
//! - [`Grasp::flange_in_object`]: where the flange must be for a grasp.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use cell_robot::GripperModel;

use crate::geometry::{Face, SurfaceSample, surface_samples};
use crate::object::ObjectModel;

/// One grasp in the object frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Grasp {
    pub id: usize,
    /// Grasp centre (the TCP), midway between the contacts.
    pub center: Point3<f64>,
    /// Gripper z: the direction the hand moves in to grasp.
    pub approach: Vector3<f64>,
    /// Gripper y: from the second contact towards the first.
    pub jaw_axis: Vector3<f64>,
    /// Distance between the contacts (m).
    pub width_m: f64,
    pub contacts: [Point3<f64>; 2],
    /// Faces the contacts lie on.
    pub faces: [usize; 2],
}

impl Grasp {
    /// The TCP frame in the object frame (x = y × z, y = jaw axis, z = approach).
    pub fn tcp_in_object(&self) -> Isometry3<f64> {
        let x = self.jaw_axis.cross(&self.approach);
        let m = Matrix3::from_columns(&[x, self.jaw_axis, self.approach]);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
        Isometry3::from_parts(Translation3::from(self.center.coords), rotation)
    }

    /// The flange frame in the object frame for `gripper`.
    pub fn flange_in_object(&self, gripper: &GripperModel) -> Isometry3<f64> {
        self.tcp_in_object() * gripper.tcp().inverse()
    }
}

/// What grasp generation needs besides the part and the hand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspParameters {
    /// Rotations about the jaw axis (the paper's grasp density).
    pub density: u32,
    /// Grid step of contact centres (m).
    pub sample_step_m: f64,
    /// Contact centres keep this far from a face's border (m).
    pub edge_margin_m: f64,
    pub mu: f64,
    /// Pads open this much wider than the part on each side when checking the hand (m).
    pub clearance_m: f64,
}

/// Every collision-free grasp of `object` alone.
pub fn plan_grasps(
    object: &ObjectModel,
    gripper: &GripperModel,
    params: &GraspParameters,
) -> Vec<Grasp> {
    let cone = params.mu.atan();
    let contacts = surface_samples(
        &object.mesh,
        &object.faces,
        params.sample_step_m,
        params.edge_margin_m,
    );
    let mut out = Vec::new();
    for (a, face_a) in object.faces.iter().enumerate() {
        for (b, face_b) in object.faces.iter().enumerate().skip(a + 1) {
            // Opposite faces: the inward normal of B within the friction cone of A's outward
            // normal flipped, i.e. n_a ≈ −n_b.
            if (-face_b.normal).dot(&face_a.normal) < (2.0 * cone).cos().max(0.0) {
                continue;
            }
            let jaw = (face_a.normal - face_b.normal).normalize();
            if jaw.dot(&face_a.normal) < cone.cos() || (-jaw).dot(&face_b.normal) < cone.cos() {
                continue;
            }
            for sample in contacts.iter().filter(|s| s.face == a) {
                let Some((pb, width)) = opposite_contact(object, sample, face_b, &jaw) else {
                    continue;
                };
                if width > gripper.stroke_m() {
                    continue;
                }
                let pair = Contact {
                    pa: sample.point,
                    pb,
                    width,
                    jaw,
                    faces: [a, b],
                };
                for approach in approaches(&jaw, params.density) {
                    let grasp = pair.grasp(out.len(), approach);
                    if hand_is_clear(object, gripper, &grasp, params.clearance_m) {
                        out.push(grasp);
                    }
                }
            }
        }
    }
    out
}

struct Contact {
    pa: Point3<f64>,
    pb: Point3<f64>,
    width: f64,
    jaw: Vector3<f64>,
    faces: [usize; 2],
}

impl Contact {
    fn grasp(&self, id: usize, approach: Vector3<f64>) -> Grasp {
        Grasp {
            id,
            center: Point3::from((self.pa.coords + self.pb.coords) / 2.0),
            approach,
            jaw_axis: self.jaw,
            width_m: self.width,
            contacts: [self.pa, self.pb],
            faces: self.faces,
        }
    }
}

/// The point of face `b` straight across from `sample` along the jaw axis, and the width.
fn opposite_contact(
    object: &ObjectModel,
    sample: &SurfaceSample,
    b: &Face,
    jaw: &Vector3<f64>,
) -> Option<(Point3<f64>, f64)> {
    let denominator = b.normal.dot(&-jaw);
    let s = (b.offset - b.normal.dot(&sample.point.coords)) / denominator;
    if s <= 0.0 {
        return None;
    }
    let pb = sample.point - jaw * s;
    let inside = b
        .triangles
        .iter()
        .any(|&t| point_in_triangle(&object.mesh.corners(t), &b.normal, &pb));
    inside.then_some((pb, s))
}

fn point_in_triangle(tri: &[Point3<f64>; 3], normal: &Vector3<f64>, p: &Point3<f64>) -> bool {
    (0..3).all(|k| {
        let (a, c) = (tri[k], tri[(k + 1) % 3]);
        (c - a).cross(&(p - a)).dot(normal) >= -1e-15
    })
}

/// `density` approach directions perpendicular to the jaw axis, starting from the
/// coordinate axis closest to that plane (so axis-aligned approaches exist).
///
/// The angles follow the van der Corput sequence (0, ½, ¼, ¾, ⅛, …of a turn): density N
/// is density N − 1 plus one direction, so raising the density never loses a grasp, and at
/// powers of two the directions are evenly spaced (8 = every 45°, as in the paper).
fn approaches(jaw: &Vector3<f64>, density: u32) -> impl Iterator<Item = Vector3<f64>> + '_ {
    let start = [Vector3::x(), Vector3::y(), Vector3::z()]
        .into_iter()
        .map(|axis| axis - jaw * axis.dot(jaw))
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))
        .unwrap_or_else(Vector3::x)
        .normalize();
    (0..density).map(move |k| {
        let angle = std::f64::consts::TAU * van_der_corput(k);
        UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(*jaw), angle) * start
    })
}

/// The k-th term of the base-2 van der Corput sequence in [0, 1).
fn van_der_corput(k: u32) -> f64 {
    k.reverse_bits() as f64 / 2f64.powi(32)
}

/// Whether the hand's boxes, opened `clearance_m` wider than the part on each side, stay
/// clear of the part.
pub fn hand_is_clear(
    object: &ObjectModel,
    gripper: &GripperModel,
    grasp: &Grasp,
    clearance_m: f64,
) -> bool {
    let opening = grasp.width_m + 2.0 * clearance_m;
    if opening > gripper.stroke_m() {
        return false;
    }
    let flange = grasp.flange_in_object(gripper);
    gripper.boxes(opening).iter().all(|b| {
        !object
            .solid
            .intersects_box(&(flange * b.pose()), &b.half_extents_m)
    })
}

#[cfg(test)]
mod tests;
