//! Pin placements (paper §III-A.2): a hull edge on the table, a surface point on the pin tip.

use nalgebra::{Point2, Point3, Vector3};

use super::{Placement, PlacementKind, placement_pose, table_rotation};
use crate::geometry::polygon::{barycentric, signed_distance_to_convex_border};
use crate::geometry::{SurfaceSample, TriMesh};
use crate::object::ObjectModel;

/// Vertices may dip this far below the table plane (m) and still count as on it.
const ON_TABLE_M: f64 = 1e-9;

/// What a pin placement search needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinParameters {
    pub length_m: f64,
    /// Friction coefficient between pin tip and part.
    pub mu: f64,
}

/// A candidate before stability ranking.
struct Candidate {
    /// Unit table normal (up) in the object frame.
    up: Vector3<f64>,
    base: Point3<f64>,
    com_height: f64,
    margin: f64,
    sample: Point3<f64>,
}

/// For every hull edge, the valid pin placement with the highest centre of mass.
pub fn pin_placements(
    object: &ObjectModel,
    samples: &[SurfaceSample],
    pin: &PinParameters,
) -> Vec<Placement> {
    let mut out = Vec::new();
    for &edge in &object.hull.edges {
        let best = samples
            .iter()
            .filter_map(|s| candidate(object, edge, s, pin))
            // Heights equal to 1e-12 m are one height: the last such sample wins, as the
            // samples come in the faces' fixed order.
            .max_by_key(|c| (c.com_height * 1e12).round() as i64);
        if let Some(c) = best {
            let [e1, e2] = edge.map(|i| object.mesh.vertices[i]);
            let pose = placement_pose(table_rotation(&c.up, &(e2 - e1)), &c.base);
            out.push(Placement {
                id: out.len(),
                kind: PlacementKind::Pin,
                pose,
                com: pose * object.com,
                contacts: vec![pose * e1, pose * e2, pose * c.sample],
                pin: Some((pose * c.base, pose * c.sample)),
                stability_margin: c.margin,
            });
        }
    }
    out
}

/// The placement of `edge` with the pin tip at `sample`, if one is valid.
fn candidate(
    object: &ObjectModel,
    edge: [usize; 2],
    sample: &SurfaceSample,
    pin: &PinParameters,
) -> Option<Candidate> {
    let (e1, e2) = (object.mesh.vertices[edge[0]], object.mesh.vertices[edge[1]]);
    let x = sample.point;
    let l = pin.length_m;
    let d = (e2 - e1).normalize();
    let along = x - e1;
    let h = along - d * along.dot(&d);
    let r = h.norm();
    // §III-A.2: the pin cannot reach a point closer to the edge's line than its length.
    if r < l {
        return None;
    }
    let u = h / r;
    let w = d.cross(&u);
    let cos = l / r;
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    // The two roots of |x − b| = l, (x − b)·(e1 − b) = 0, (x − b)·(e2 − b) = 0: the table
    // plane contains the edge and lies at distance l from x, below it.
    for sign in [1.0, -1.0] {
        let up = u * cos + w * (sign * sin);
        let base = x - up * l;
        if let Some(c) = check(object, edge, sample, pin, up, base) {
            return Some(c);
        }
    }
    None
}

fn check(
    object: &ObjectModel,
    edge: [usize; 2],
    sample: &SurfaceSample,
    pin: &PinParameters,
    up: Vector3<f64>,
    base: Point3<f64>,
) -> Option<Candidate> {
    let e1 = object.mesh.vertices[edge[0]];
    // The whole part above the table plane.
    if !above_plane(&object.mesh, &e1, &up) {
        return None;
    }
    // Friction: the pin pushes along its axis; that must lie in the friction cone about the
    // inward normal of the touched face, or the part slides off the tip.
    let cos_angle = (-sample.normal).dot(&up);
    if cos_angle < (1.0 / (1.0 + pin.mu * pin.mu)).sqrt() {
        return None;
    }
    // The pin segment from the base up to the tip must not pass through the part.
    let start = sample.point - up * 1e-6;
    if object
        .solid
        .cast_ray(&start, &-up, pin.length_m - 2e-6)
        .is_some()
    {
        return None;
    }
    // Stability: the centre of mass projects inside triangle (e1, e2, base).
    let helper = if up.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let a = up.cross(&helper).normalize();
    let b = up.cross(&a);
    let flat = |p: &Point3<f64>| Point2::new(p.coords.dot(&a), p.coords.dot(&b));
    let e2 = object.mesh.vertices[edge[1]];
    let (p1, p2, pb, pc) = (flat(&e1), flat(&e2), flat(&base), flat(&object.com));
    if barycentric(&pc, &p1, &p2, &pb).iter().any(|w| *w <= 1e-9) {
        return None;
    }
    let com_height = (object.com - e1).dot(&up);
    let mut triangle = vec![p1, p2, pb];
    if crate::geometry::polygon::cross(&p1, &p2, &pb) < 0.0 {
        triangle.reverse();
    }
    let margin = signed_distance_to_convex_border(&triangle, &pc) / com_height;
    Some(Candidate {
        up,
        base,
        com_height,
        margin,
        sample: sample.point,
    })
}

fn above_plane(mesh: &TriMesh, on_plane: &Point3<f64>, up: &Vector3<f64>) -> bool {
    mesh.vertices
        .iter()
        .all(|v| (v - on_plane).dot(up) >= -ON_TABLE_M)
}
