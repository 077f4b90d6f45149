//! Collision and ray queries: the one module that speaks parry3d (and its f32 glam types).
//!
//! - [`convex_hull_triangles`]: hull triangles as indices into the caller's f64 points, so
//!   all geometry after the hull stays exact f64.
//! - [`CollisionWorld`]: robot links, hand boxes, table, pin, a resting and a carried part;
//!   [`CollisionWorld::check`] reports the first [`Hit`].
//! - [`SolidShape`]: a part as parry sees it (exact cuboids for box unions, a closed
//!   triangle mesh otherwise), with [`SolidShape::intersects_box`] for hand boxes and
//!   [`SolidShape::cast_ray`] for the pin segment.
//!
//! parry computes in f32: about 1e-8 m at the scale of a part. Queries that decide
//! contact take an explicit clearance well above that.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::math::{Pose, Rot3, Vec3};
use parry3d::query::Ray;
use parry3d::shape::{Cuboid, SharedShape};

mod world;

pub use world::{CollisionWorld, Fixtures, Hit, PLACE_CONTACT_M, Situation};

/// The part's shape in its object frame.
#[derive(Clone)]
pub struct SolidShape {
    pub(crate) shape: SharedShape,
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
    // parry returns copies of input points; map each back to the nearest original.
    let original: Vec<usize> = hull_points
        .iter()
        .map(|h| {
            (0..input.len())
                .min_by(|&a, &b| {
                    (input[a] - *h)
                        .length_squared()
                        .total_cmp(&(input[b] - *h).length_squared())
                })
                .unwrap_or(0)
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
    /// A union of boxes (min, max corners): exact, and solid inside.
    pub fn from_boxes(boxes: &[(Point3<f64>, Point3<f64>)]) -> Self {
        let parts = boxes
            .iter()
            .map(|(lo, hi)| {
                let center = Point3::from((lo.coords + hi.coords) / 2.0);
                let half = (hi - lo) / 2.0;
                (
                    Pose::from_translation(point3(&center)),
                    SharedShape::new(Cuboid::new(vec3(&half))),
                )
            })
            .collect();
        Self {
            shape: SharedShape::compound(parts),
        }
    }

    /// A closed mesh, solid inside through parry's convex decomposition.
    pub fn from_closed_mesh(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> Self {
        let v: Vec<Vec3> = vertices.iter().map(point3).collect();
        Self {
            shape: SharedShape::convex_decomposition(&v, triangles),
        }
    }

    /// Whether an axis-aligned box (in `box_pose`'s frame, given by centre and half
    /// extents) placed at `box_pose` in the object frame overlaps the part.
    pub fn intersects_box(&self, box_pose: &Isometry3<f64>, half_extents: &Vector3<f64>) -> bool {
        let cuboid = Cuboid::new(vec3(half_extents));
        parry3d::query::intersection_test(
            &pose(box_pose),
            &cuboid,
            &Pose::IDENTITY,
            self.shape.as_ref(),
        )
        .map_or(true, |hit| hit.intersecting)
    }

    /// Distance along `dir` (unit) from `origin` to the part's surface within `max_m`,
    /// treating the part as hollow (a ray starting inside still finds the surface).
    pub fn cast_ray(&self, origin: &Point3<f64>, dir: &Vector3<f64>, max_m: f64) -> Option<f64> {
        let ray = Ray::new(point3(origin), vec3(dir));
        self.shape
            .cast_ray(&Pose::IDENTITY, &ray, max_m as f32, false)
            .map(f64::from)
    }
}

/// Whether the hand at `flange` (table frame: table top z = 0, pin base at the origin)
/// with jaw opening `opening_m` stays above the table and clear of a pin of
/// (length, radius) standing at the origin.
pub fn hand_clear_of_fixtures(
    gripper: &cell_config::robot::GripperModel,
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
