//! Collision and ray queries: the one module that speaks parry3d (and its f32 glam types).
//!
//! - [`convex_hull_triangles`]: hull triangles as indices into the caller's f64 points, so
//!   all geometry after the hull stays exact f64.
//! - [`CollisionWorld`]: robot links, hand boxes, table, pin, a resting and a carried part;
//!   [`CollisionWorld::check`] reports the first [`Hit`].
//! - [`SolidShape`]: a part: the solid its closed triangle mesh bounds, the same for a
//!   built-in part and a user's mesh, queried exactly in f64 by `solid` (not parry, whose
//!   GJK misjudges boxes near triangles), with [`SolidShape::intersects_box`] for hand
//!   boxes and [`SolidShape::cast_ray`] for the pin segment.
//!
//! parry computes in f32: about 1e-8 m at the scale of a part. Queries that decide
//! contact take an explicit clearance well above that.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::math::{Pose, Rot3, Vec3};
use parry3d::shape::Cuboid;

mod solid;
mod world;

pub use world::{CollisionWorld, FAR_ENOUGH_M, Fixtures, Hit, Moving, PLACE_CONTACT_M, Situation};

/// The part's shape in its object frame: the solid its closed triangle mesh bounds.
#[derive(Clone)]
pub struct SolidShape {
    pub(crate) mesh: std::sync::Arc<solid::SolidMesh>,
}

pub(crate) fn vec3(v: &Vector3<f64>) -> Vec3 {
    Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

fn point3(p: &Point3<f64>) -> Vec3 {
    vec3(&p.coords)
}

/// nalgebra isometry → parry pose.
pub(crate) fn pose(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        vec3(&iso.translation.vector),
        Rot3::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// Triangles of the convex hull of `points`, indexing `points`; `None` for degenerate
/// (flat or too few) point sets.
pub fn convex_hull_triangles(points: &[Point3<f64>]) -> Option<Vec<[usize; 3]>> {
    let input: Vec<Vec3> = points.iter().map(point3).collect();
    let (hull_points, triangles) = parry3d::transformation::try_convex_hull(&input).ok()?;
    // parry returns copies of input points: map each back by its bits (the first of
    // equal points), which takes linear time where a nearest search took quadratic.
    let mut index: std::collections::HashMap<[u32; 3], usize> =
        std::collections::HashMap::with_capacity(input.len());
    for (i, p) in input.iter().enumerate() {
        index.entry([p.x, p.y, p.z].map(f32::to_bits)).or_insert(i);
    }
    let original: Vec<usize> = hull_points
        .iter()
        .map(|h| {
            index
                .get(&[h.x, h.y, h.z].map(f32::to_bits))
                .copied()
                .unwrap_or_else(|| {
                    (0..input.len())
                        .min_by(|&a, &b| {
                            (input[a] - *h)
                                .length_squared()
                                .total_cmp(&(input[b] - *h).length_squared())
                        })
                        .unwrap_or(0)
                })
        })
        .collect();
    let triangles: Vec<[usize; 3]> = triangles
        .iter()
        .map(|t| t.map(|i| original[i as usize]))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    (triangles.len() >= 4).then_some(triangles)
}

impl SolidShape {
    /// The solid a closed, outward-oriented mesh bounds (checked by the caller:
    /// [`TriMesh::validate_closed`](crate::geometry::TriMesh::validate_closed)); `None`
    /// for a mesh without triangles.
    pub fn from_closed_mesh(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> Option<Self> {
        Some(Self {
            mesh: std::sync::Arc::new(solid::SolidMesh::new(vertices, triangles)?),
        })
    }

    /// The solid of a closed mesh that bounds exactly the union of `boxes` (axis-aligned,
    /// min and max corners in the mesh's frame), as a built-in part's does: the same
    /// answers, boxes and balls queried against the boxes.
    pub fn from_box_union(
        vertices: &[Point3<f64>],
        triangles: &[[u32; 3]],
        boxes: &[(Point3<f64>, Point3<f64>)],
    ) -> Option<Self> {
        let mesh = solid::SolidMesh::new(vertices, triangles)?.with_boxes(boxes);
        Some(Self {
            mesh: std::sync::Arc::new(mesh),
        })
    }

    /// Whether a box (centre and axes from `box_pose`, half extents along them) in the
    /// object frame overlaps the part's solid.
    pub fn intersects_box(&self, box_pose: &Isometry3<f64>, half_extents: &Vector3<f64>) -> bool {
        self.mesh.intersects(&solid::Convex::Cuboid {
            pose: *box_pose,
            half: *half_extents,
        })
    }

    /// Whether a cylinder (axis along `axis_pose`'s y, centred on its origin) in the
    /// object frame overlaps the part's solid.
    pub fn intersects_cylinder(
        &self,
        axis_pose: &Isometry3<f64>,
        half_length: f64,
        radius: f64,
    ) -> bool {
        self.mesh.intersects(&solid::Convex::Cylinder {
            pose: *axis_pose,
            half_length,
            radius,
        })
    }

    /// Whether a ball in the object frame overlaps the part's solid.
    pub fn intersects_ball(&self, center: &Point3<f64>, radius: f64) -> bool {
        self.mesh.intersects(&solid::Convex::Ball {
            center: *center,
            radius,
        })
    }

    /// Whether `point` (object frame) lies inside the part.
    pub fn contains(&self, point: &Point3<f64>) -> bool {
        self.mesh.contains(point)
    }

    /// Distance along `dir` (unit) from `origin` to the part's surface within `max_m`,
    /// treating the part as hollow (a ray starting inside still finds the surface).
    pub fn cast_ray(&self, origin: &Point3<f64>, dir: &Vector3<f64>, max_m: f64) -> Option<f64> {
        self.mesh.cast_ray(origin, dir, max_m)
    }
}

/// Whether the hand at `flange` (table frame: table top z = 0, pin base at the origin)
/// with jaw opening `opening_m` stays above the table and clear of a pin of
/// (length, radius) standing at the origin.
pub fn hand_clear_of_fixtures(
    gripper: &cell_robot::GripperModel,
    flange: &Isometry3<f64>,
    opening_m: f64,
    pin: Option<(f64, f64)>,
) -> bool {
    let pin_shape = pin.map(|(length, radius)| {
        let upright = Isometry3::from_parts(
            nalgebra::Translation3::new(0.0, 0.0, length / 2.0),
            nalgebra::UnitQuaternion::from_axis_angle(
                &Vector3::x_axis(),
                std::f64::consts::FRAC_PI_2,
            ),
        );
        (
            pose(&upright),
            parry3d::shape::Cylinder::new((length / 2.0) as f32, radius as f32),
        )
    });
    gripper.boxes(opening_m).iter().all(|b| {
        let at = flange * b.pose();
        let h = b.half_extents_m;
        let above_table = (0..8).all(|k| {
            let corner = nalgebra::Point3::new(
                if k & 1 == 0 { -h.x } else { h.x },
                if k & 2 == 0 { -h.y } else { h.y },
                if k & 4 == 0 { -h.z } else { h.z },
            );
            (at * corner).z >= 0.0
        });
        above_table
            && pin_shape.as_ref().is_none_or(|(pin_pose, cylinder)| {
                !parry3d::query::intersection_test(
                    &pose(&at),
                    &Cuboid::new(vec3(&h)),
                    pin_pose,
                    cylinder,
                )
                .map_or(true, |hit| hit.intersecting)
            })
    })
}
