//! The bodies the collision world compares, pair by pair: a placed parry shape or the part
//! as an exact solid ([`Body`]), their bounds, and whether two intersect or how far apart
//! they are, with parry's f32 tests skipped where the boxes alone decide.
//! [`super::CollisionWorld`] visits the pairs.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::math::{Pose, Vec3};
use parry3d::shape::{Shape, SharedShape};

use crate::collision::solid::{Convex, SolidMesh};
use crate::collision::{SolidShape, pose};

pub(super) struct Placed {
    pub(super) at: Isometry3<f64>,
    pub(super) shape: SharedShape,
}

impl Placed {
    pub(super) fn body(&self) -> Body<'_> {
        Body::shape(self.at, self.shape.as_ref())
    }
}

/// A shape at a pose, borrowed for one query: a parry primitive, or the part's solid.
#[derive(Clone, Copy)]
pub(super) enum Body<'a> {
    Shape {
        at: Isometry3<f64>,
        pose: Pose,
        shape: &'a dyn Shape,
    },
    Part {
        at: Isometry3<f64>,
        solid: &'a SolidMesh,
    },
}

impl<'a> Body<'a> {
    pub(super) fn shape(at: Isometry3<f64>, shape: &'a dyn Shape) -> Self {
        Body::Shape {
            at,
            pose: pose(&at),
            shape,
        }
    }

    pub(super) fn part(part: &'a SolidShape, at: Isometry3<f64>) -> Self {
        Body::Part {
            at,
            solid: &part.mesh,
        }
    }

    /// World-frame bounds (min, max).
    pub(super) fn bounds(&self) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            // In f64 from the shape's own extents (parry's support-map bounds of a
            // cylinder cost more than its distance query).
            Body::Shape { at, pose, shape } => as_convex(*at, *shape).map_or_else(
                || {
                    let b = shape.compute_aabb(pose);
                    let v = |p: Vec3| Vector3::new(p.x as f64, p.y as f64, p.z as f64);
                    (v(b.mins), v(b.maxs))
                },
                |c| c.bounds_lo_hi(),
            ),
            Body::Part { at, solid } => solid.bounds_at(at),
        }
    }
}

/// A parry primitive at `at` (world) in the frame of a part at `part_at`; `None` for a
/// shape the part's queries do not know (none in this world).
pub(super) fn in_part_frame(
    at: &Isometry3<f64>,
    shape: &dyn Shape,
    part_at: &Isometry3<f64>,
) -> Option<Convex> {
    as_convex(part_at.inverse() * at, shape)
}

/// A parry primitive at `pose` as the solid's queries see it; `None` for a shape they do
/// not know.
pub(super) fn as_convex(pose: Isometry3<f64>, shape: &dyn Shape) -> Option<Convex> {
    if let Some(c) = shape.as_cuboid() {
        let h = c.half_extents;
        return Some(Convex::Cuboid {
            pose,
            half: Vector3::new(h.x as f64, h.y as f64, h.z as f64),
        });
    }
    if let Some(c) = shape.as_cylinder() {
        return Some(Convex::Cylinder {
            pose,
            half_length: c.half_height as f64,
            radius: c.radius as f64,
        });
    }
    shape.as_ball().map(|b| Convex::Ball {
        center: Point3::from(pose.translation.vector),
        radius: b.radius as f64,
    })
}

/// Two bodies as the queries see them.
pub(super) enum Pair<'a> {
    Shapes(&'a Pose, &'a dyn Shape, &'a Pose, &'a dyn Shape),
    /// The part and the other body in its frame (`None`: a shape it does not know).
    WithPart(&'a SolidMesh, Option<Convex>),
    /// One part per situation: never two.
    Parts,
}

pub(super) fn pair<'a>(a: &'a Body, b: &'a Body) -> Pair<'a> {
    match (a, b) {
        (
            Body::Shape {
                pose: pa,
                shape: sa,
                ..
            },
            Body::Shape {
                pose: pb,
                shape: sb,
                ..
            },
        ) => Pair::Shapes(pa, *sa, pb, *sb),
        (Body::Part { at: part_at, solid }, Body::Shape { at, shape, .. })
        | (Body::Shape { at, shape, .. }, Body::Part { at: part_at, solid }) => {
            Pair::WithPart(solid, in_part_frame(at, *shape, part_at))
        }
        (Body::Part { .. }, Body::Part { .. }) => Pair::Parts,
    }
}

/// Whether two bodies share a point (touching counts for a part).
pub(super) fn intersects(a: &Body, b: &Body) -> bool {
    match pair(a, b) {
        // Bodies whose bounding boxes are well apart are apart: the exact test (most of
        // a moment's collision time) is skipped.
        Pair::Shapes(..) if boxes_apart(a.bounds(), b.bounds(), SEPARATED_M) => false,
        Pair::Shapes(pa, sa, pb, sb) => {
            parry3d::query::intersection_test(pa, sa, pb, sb).map_or(true, |hit| hit.intersecting)
        }
        Pair::WithPart(solid, other) => other.is_none_or(|p| solid.intersects(&p)),
        Pair::Parts => true,
    }
}

/// How far `distance` looks for a part's nearest triangle (m): farther counts as this far,
/// which is all conservative advancement needs of a lower bound.
pub(super) const PART_DISTANCE_HORIZON_M: f64 = 0.25;

/// A lower bound of the distance between two bodies (0 when they share a point): exact
/// between parry primitives, capped at [`PART_DISTANCE_HORIZON_M`] for the part.
pub(super) fn distance(a: &Body, b: &Body) -> f64 {
    match pair(a, b) {
        Pair::Shapes(pa, sa, pb, sb) => {
            parry3d::query::distance(pa, sa, pb, sb).map_or(0.0, |d| f64::from(d.distance))
        }
        Pair::WithPart(solid, other) => {
            other.map_or(0.0, |p| solid.distance(&p, PART_DISTANCE_HORIZON_M))
        }
        Pair::Parts => 0.0,
    }
}

/// The gap between two bodies' bounding boxes: a lower bound of their distance.
pub(super) fn bounds_gap(a: &Body, b: &Body) -> f64 {
    boxes_gap(a.bounds(), b.bounds())
}

/// Bounding boxes this far apart (m) along an axis: the pair cannot touch, and parry's
/// exact test is skipped. Far above f32 rounding (under a micrometre here) and above the
/// gaps where parry's f32 GJK has been seen to call a thin cylinder and a box touching
/// when they are not (2-10 mm: a finger box and the pin, 29 pairs in `planner experiment
/// --stride 2`), so every verdict nearer than this is still parry's, those included.
pub(super) const SEPARATED_M: f64 = 0.02;

/// Whether two (min, max) boxes are more than `margin` apart along some axis.
pub(super) fn boxes_apart(
    (a_lo, a_hi): (Vector3<f64>, Vector3<f64>),
    (b_lo, b_hi): (Vector3<f64>, Vector3<f64>),
    margin: f64,
) -> bool {
    (0..3).any(|i| a_lo[i] - b_hi[i] > margin || b_lo[i] - a_hi[i] > margin)
}

/// The gap between two (min, max) boxes.
pub(super) fn boxes_gap(
    (a_lo, a_hi): (Vector3<f64>, Vector3<f64>),
    (b_lo, b_hi): (Vector3<f64>, Vector3<f64>),
) -> f64 {
    (a_lo - b_hi)
        .sup(&(b_lo - a_hi))
        .sup(&Vector3::zeros())
        .norm()
}
