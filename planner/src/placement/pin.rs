//! Pin placements (paper §III-A.2): a hull edge on the table, a surface point on the pin tip.
//!
//! The paper's pin touches at a point on its axis. The cell's pin has a radius and a tip
//! ([`PinTip`]): a round tip's centre lies `r` off the face along its normal, so the
//! paper's construction holds for that centre and a pin `r` shorter; a flat tip touches at
//! its rim, so the tip's centre lies `r` off the contact along the face normal's
//! horizontal part, which depends on the table plane the construction finds: a few
//! fixed-point rounds settle it. The contact point, the friction cone and the support
//! triangle stay the paper's.

use cell_sim::PinTip;
use std::f64::consts::PI;

use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};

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
    pub radius_m: f64,
    pub tip: PinTip,
    pub choice: LeanChoice,
}

/// Which of an edge's valid leans the search keeps (`[planner] lean_choice`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeanChoice {
    /// The highest centre of mass (the paper's rule).
    Paper,
    /// The widest support margin: the centre of mass farthest inside the support
    /// triangle (edge and contact), over its height.
    Margin,
}

impl LeanChoice {
    /// The cell file's `lean_choice` ("margin", else the paper's).
    pub fn of_cell(config: &cell_config::CellConfig) -> Self {
        match config.planner.lean_choice.as_str() {
            "margin" => Self::Margin,
            _ => Self::Paper,
        }
    }
}

/// Fixed-point rounds that place a flat tip's centre (each moves it by far less than the
/// last; 8 leave it within 1e-12 m for the parts here).
const FLAT_TIP_ROUNDS: usize = 8;

/// A candidate before stability ranking.
struct Candidate {
    /// Unit table normal (up) in the object frame.
    up: Vector3<f64>,
    base: Point3<f64>,
    /// The pin's top on its axis.
    top: Point3<f64>,
    com_height: f64,
    margin: f64,
    sample: Point3<f64>,
}

/// For every hull edge, the valid pin placement `pin.choice` picks: the highest centre of
/// mass, or the widest support margin.
pub fn pin_placements(
    object: &ObjectModel,
    samples: &[SurfaceSample],
    pin: &PinParameters,
) -> Vec<Placement> {
    let mut out = Vec::new();
    for &edge in &object.hull.edges {
        let candidates = samples
            .iter()
            .filter_map(|s| candidate(object, edge, s, pin));
        // Values equal to 1e-12 are one value: the last such sample wins, as the samples
        // come in the faces' fixed order.
        let best = match pin.choice {
            LeanChoice::Paper => candidates.max_by_key(|c| (c.com_height * 1e12).round() as i64),
            LeanChoice::Margin => candidates.max_by_key(|c| (c.margin * 1e12).round() as i64),
        };
        if let Some(c) = best {
            let [e1, e2] = edge.map(|i| object.mesh.vertices[i]);
            let pose = placement_pose(table_rotation(&c.up, &(e2 - e1)), &c.base);
            out.push(Placement {
                id: out.len(),
                kind: PlacementKind::Pin,
                pose,
                com: pose * object.com,
                contacts: vec![pose * e1, pose * e2, pose * c.sample],
                pin: Some((pose * c.base, pose * c.top)),
                stability_margin: c.margin,
            });
        }
    }
    out
}

/// The placement of `edge` with the pin touching at `sample`, if one is valid.
fn candidate(
    object: &ObjectModel,
    edge: [usize; 2],
    sample: &SurfaceSample,
    pin: &PinParameters,
) -> Option<Candidate> {
    let (e1, e2) = (object.mesh.vertices[edge[0]], object.mesh.vertices[edge[1]]);
    let x = sample.point;
    let (l, r) = (pin.length_m, pin.radius_m);
    for sign in [1.0, -1.0] {
        let solved = match pin.tip {
            PinTip::Point => table_plane(&e1, &e2, &x, l, sign).map(|up| (up, x)),
            PinTip::Round => {
                // The tip sphere's centre, tangent to the face at x.
                let centre = x + sample.normal * r;
                table_plane(&e1, &e2, &centre, l - r, sign).map(|up| (up, centre + up * r))
            }
            PinTip::Flat => {
                let mut solved = table_plane(&e1, &e2, &x, l, sign).map(|up| (up, x));
                for _ in 0..FLAT_TIP_ROUNDS {
                    let Some((up, _)) = solved else { break };
                    let across = sample.normal - up * sample.normal.dot(&up);
                    let top = if across.norm() > 1e-12 {
                        x + across.normalize() * r
                    } else {
                        x
                    };
                    solved = table_plane(&e1, &e2, &top, l, sign).map(|up| (up, top));
                }
                solved
            }
        };
        let Some((up, top)) = solved else { continue };
        let base = top - up * l;
        if let Some(c) = check(object, edge, sample, pin, up, base, top) {
            return Some(c);
        }
    }
    None
}

/// The up direction of a table plane that contains the edge (e1, e2) and lies `length`
/// below `top` (§III-A.2: |top − b| = l, (top − b)·(e1 − b) = 0, (top − b)·(e2 − b) = 0),
/// for one of its two roots; none when `top` is closer to the edge's line than `length`.
fn table_plane(
    e1: &Point3<f64>,
    e2: &Point3<f64>,
    top: &Point3<f64>,
    length: f64,
    sign: f64,
) -> Option<Vector3<f64>> {
    let d = (e2 - e1).normalize();
    let along = top - e1;
    let h = along - d * along.dot(&d);
    let r = h.norm();
    if r < length || length <= 0.0 {
        return None;
    }
    let u = h / r;
    let w = d.cross(&u);
    let cos = length / r;
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    Some(u * cos + w * (sign * sin))
}

fn check(
    object: &ObjectModel,
    edge: [usize; 2],
    sample: &SurfaceSample,
    pin: &PinParameters,
    up: Vector3<f64>,
    base: Point3<f64>,
    top: Point3<f64>,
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
    // The pin's body, from its base to its tip, must not pass through the part.
    if !pin_clear_of_part(object, pin, &up, &base, &top) {
        return None;
    }
    // Stability: the centre of mass projects inside triangle (e1, e2, contact); the pin
    // pushes straight up (a frictionless table takes no sideways force), at the contact.
    let helper = if up.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let a = up.cross(&helper).normalize();
    let b = up.cross(&a);
    let flat = |p: &Point3<f64>| Point2::new(p.coords.dot(&a), p.coords.dot(&b));
    let e2 = object.mesh.vertices[edge[1]];
    let (p1, p2, pb, pc) = (flat(&e1), flat(&e2), flat(&sample.point), flat(&object.com));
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
        top,
        com_height,
        margin,
        sample: sample.point,
    })
}

/// How far the pin's body is shrunk at its tip for the collision test (m), so the tip
/// contact itself does not count; anything of the part closer to the pin than this
/// elsewhere is missed, which the physics check of robust placements still sees.
const PIN_CONTACT_CLEARANCE_M: f64 = 2e-4;

/// Whether the pin standing on `base` (axis `up`, tip touching at `top`) stays clear of the
/// part everywhere but at the contact: as the cell's pin is, a cylinder of its radius with
/// a flat or round tip; the paper's point-contact pin is its axis.
pub(super) fn pin_clear_of_part(
    object: &ObjectModel,
    pin: &PinParameters,
    up: &Vector3<f64>,
    base: &Point3<f64>,
    top: &Point3<f64>,
) -> bool {
    let (l, r, gap) = (pin.length_m, pin.radius_m, PIN_CONTACT_CLEARANCE_M);
    let rod = |length: f64| {
        let rotation = UnitQuaternion::rotation_between(&Vector3::y(), up)
            .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI));
        let centre = base + up * (length / 2.0);
        let pose = Isometry3::from_parts(Translation3::from(centre.coords), rotation);
        !object.solid.intersects_cylinder(&pose, length / 2.0, r)
    };
    match pin.tip {
        PinTip::Point => object
            .solid
            .cast_ray(&(top - up * 1e-6), &-up, l - 2e-6)
            .is_none(),
        // The tip's centre is `top`'s axis point; the rim contact is `gap` above the rod.
        PinTip::Flat => rod(l - gap),
        // The rod up to the hemisphere's centre, and the hemisphere a hair smaller.
        PinTip::Round => {
            let centre = base + up * (l - r);
            rod(l - r - gap) && !object.solid.intersects_ball(&centre, r - gap)
        }
    }
}

fn above_plane(mesh: &TriMesh, on_plane: &Point3<f64>, up: &Vector3<f64>) -> bool {
    mesh.vertices
        .iter()
        .all(|v| (v - on_plane).dot(up) >= -ON_TABLE_M)
}
