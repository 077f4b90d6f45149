//! The pieces the solid is queried with and built from: a [`Convex`] primitive (box,
//! cylinder, ball) in the part's frame, with its bounds, its inside test and its gap to a
//! triangle or a box, and the axis-aligned box ([`Aabb`]) of the triangle tree.
//! [`super::SolidMesh`] and the collision world use them.

use nalgebra::{Isometry3, Point3, Vector3};

use super::gaps::{box_triangle_gap, closest_on_triangle, cylinder_triangle_gap};

/// A convex primitive in the part's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Convex {
    /// Centre and axes from `pose`; half extents along its x, y and z.
    Cuboid {
        pose: Isometry3<f64>,
        half: Vector3<f64>,
    },
    /// Axis along the pose's y (as parry's cylinders), centred on its origin.
    Cylinder {
        pose: Isometry3<f64>,
        half_length: f64,
        radius: f64,
    },
    Ball {
        center: Point3<f64>,
        radius: f64,
    },
}

impl Convex {
    pub(super) fn center(&self) -> Point3<f64> {
        match self {
            Convex::Cuboid { pose, .. } | Convex::Cylinder { pose, .. } => {
                Point3::from(pose.translation.vector)
            }
            Convex::Ball { center, .. } => *center,
        }
    }

    /// Axis-aligned bounds (min, max) in the frame the primitive is given in.
    pub(in crate::collision) fn bounds_lo_hi(&self) -> (Vector3<f64>, Vector3<f64>) {
        let b = self.bounds();
        (b.lo.coords, b.hi.coords)
    }

    /// Axis-aligned bounds in the part's frame.
    pub(super) fn bounds(&self) -> Aabb {
        let extent = match self {
            Convex::Cuboid { pose, half } => {
                let r = pose.rotation.to_rotation_matrix();
                Vector3::from_fn(|i, _| (0..3).map(|j| r[(i, j)].abs() * half[j]).sum())
            }
            Convex::Cylinder {
                pose,
                half_length,
                radius,
            } => {
                let axis = pose.rotation * Vector3::y();
                Vector3::from_fn(|i, _| {
                    axis[i].abs() * half_length + radius * (1.0 - axis[i] * axis[i]).max(0.0).sqrt()
                })
            }
            Convex::Ball { radius, .. } => Vector3::repeat(*radius),
        };
        let c = self.center();
        Aabb {
            lo: c - extent,
            hi: c + extent,
        }
    }

    pub(super) fn contains(&self, p: &Point3<f64>) -> bool {
        match self {
            Convex::Cuboid { pose, half } => {
                let local = pose.inverse_transform_point(p);
                (0..3).all(|i| local[i].abs() <= half[i])
            }
            Convex::Cylinder {
                pose,
                half_length,
                radius,
            } => {
                let local = pose.inverse_transform_point(p);
                local.y.abs() <= *half_length && local.x.hypot(local.z) <= *radius
            }
            Convex::Ball { center, radius } => (p - center).norm() <= *radius,
        }
    }

    /// A lower bound of the distance from this primitive to triangle `t`: 0 when they
    /// meet, and exact for a box facing the triangle. Once the bound reaches `enough` it
    /// may stop there (the caller needs no more: that triangle is not the nearest, or
    /// does not touch).
    pub(super) fn gap_to(&self, t: &[Point3<f64>; 3], enough: f64) -> f64 {
        match self {
            Convex::Cuboid { pose, half } => box_triangle_gap(pose, half, t, enough),
            Convex::Cylinder {
                pose,
                half_length,
                radius,
            } => cylinder_triangle_gap(pose, *half_length, *radius, t),
            // (Cheap enough to finish.)
            Convex::Ball { center, radius } => {
                ((closest_on_triangle(center, t) - center).norm() - radius).max(0.0)
            }
        }
    }
}

impl Convex {
    /// A lower bound of the distance from this box or ball to the axis-aligned box `b`:
    /// 0 when they meet (exact for the ball). A box may stop once the bound reaches
    /// `enough`. Cylinders are not asked (`f64::NAN`).
    pub(super) fn gap_to_box(&self, b: &Aabb, enough: f64) -> f64 {
        let center = nalgebra::center(&b.lo, &b.hi);
        let extent = (b.hi - b.lo) / 2.0;
        match self {
            Convex::Ball { center: c, radius } => {
                let outside = ((c - center).abs() - extent).sup(&Vector3::zeros());
                (outside.norm() - radius).max(0.0)
            }
            Convex::Cuboid { pose, half } => {
                let offset = pose.translation.vector - center.coords;
                let r = pose.rotation.to_rotation_matrix();
                let axes = [0, 1, 2].map(|j| r.matrix().column(j).into_owned());
                // The gap of the two projections on `n` (0 when they overlap), in
                // units of |n| only when positive: most axes overlap.
                let gap_on = |n: &Vector3<f64>| -> f64 {
                    let r_box: f64 = (0..3).map(|i| extent[i] * n[i].abs()).sum();
                    let r_other: f64 = (0..3).map(|j| half[j] * n.dot(&axes[j]).abs()).sum();
                    let gap = n.dot(&offset).abs() - r_box - r_other;
                    if gap <= 0.0 {
                        return 0.0;
                    }
                    let norm = n.norm();
                    // Parallel edges cross to no axis.
                    if norm < 1e-12 { 0.0 } else { gap / norm }
                };
                let faces = [Vector3::x(), Vector3::y(), Vector3::z()];
                let mut gap = 0.0f64;
                for n in faces.iter().chain(&axes) {
                    if gap >= enough {
                        return gap;
                    }
                    gap = gap.max(gap_on(n));
                }
                for e in &faces {
                    for a in &axes {
                        if gap >= enough {
                            return gap;
                        }
                        gap = gap.max(gap_on(&e.cross(a)));
                    }
                }
                gap
            }
            Convex::Cylinder { .. } => f64::NAN,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Aabb {
    pub(super) lo: Point3<f64>,
    pub(super) hi: Point3<f64>,
}

impl Aabb {
    pub(super) fn of(points: &[Point3<f64>]) -> Self {
        let mut b = Aabb {
            lo: points[0],
            hi: points[0],
        };
        for p in &points[1..] {
            b.lo = b.lo.inf(p);
            b.hi = b.hi.sup(p);
        }
        b
    }

    pub(super) fn join(&self, other: &Aabb) -> Aabb {
        Aabb {
            lo: self.lo.inf(&other.lo),
            hi: self.hi.sup(&other.hi),
        }
    }

    /// The gap between two boxes (0 when they overlap): a lower bound of any distance
    /// between what they hold.
    pub(super) fn gap(&self, other: &Aabb) -> f64 {
        (self.lo - other.hi)
            .sup(&(other.lo - self.hi))
            .sup(&Vector3::zeros())
            .norm()
    }

    /// Where `origin + s·dir` (s in [0, max]) enters and leaves the box, if it does.
    pub(super) fn ray_span(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max: f64,
    ) -> Option<(f64, f64)> {
        let (mut near, mut far) = (0.0f64, max);
        for i in 0..3 {
            if dir[i].abs() < 1e-300 {
                if origin[i] < self.lo[i] || origin[i] > self.hi[i] {
                    return None;
                }
                continue;
            }
            let (a, b) = (
                (self.lo[i] - origin[i]) / dir[i],
                (self.hi[i] - origin[i]) / dir[i],
            );
            near = near.max(a.min(b));
            far = far.min(a.max(b));
            if near > far {
                return None;
            }
        }
        Some((near, far))
    }
}
