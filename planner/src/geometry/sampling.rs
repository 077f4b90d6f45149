//! Pin-contact candidates on a part's surface (paper §III-A.1): per face, a grid along the
//! face's two principal axes, without samples near the face's border.

use std::collections::BTreeSet;

use nalgebra::{Matrix3, Point2, Point3, SymmetricEigen, Vector3};

use super::polygon::{barycentric, distance_to_segment};
use super::{Face, TriMesh};

/// One sample on the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceSample {
    pub point: Point3<f64>,
    /// Outward normal of its face.
    pub normal: Vector3<f64>,
    /// Index of its face.
    pub face: usize,
}

/// Grid samples at `step_m` on every face, dropping those within `margin_m` of a border.
pub fn surface_samples(
    mesh: &TriMesh,
    faces: &[Face],
    step_m: f64,
    margin_m: f64,
) -> Vec<SurfaceSample> {
    let mut out = Vec::new();
    for (index, face) in faces.iter().enumerate() {
        let frame = FaceFrame::new(mesh, face);
        for p in frame.grid(step_m) {
            if frame.contains(&p) && frame.border_distance(&p) >= margin_m - 1e-12 {
                out.push(SurfaceSample {
                    point: frame.lift(&p),
                    normal: face.normal,
                    face: index,
                });
            }
        }
    }
    out
}

/// A face in its principal-axis plane coordinates.
struct FaceFrame {
    origin: Point3<f64>,
    axes: [Vector3<f64>; 2],
    triangles: Vec<[Point2<f64>; 3]>,
    border: Vec<[Point2<f64>; 2]>,
}

impl FaceFrame {
    fn new(mesh: &TriMesh, face: &Face) -> Self {
        let origin = face.centroid;
        // Border: edges of the face's triangles whose reverse is not in the face. A sorted
        // set keeps their order, and so the sums over them, the same in every process.
        let edges: BTreeSet<(u32, u32)> = face
            .triangles
            .iter()
            .flat_map(|&t| {
                let tri = mesh.triangles[t];
                (0..3).map(move |k| (tri[k], tri[(k + 1) % 3]))
            })
            .collect();
        let border_edges: Vec<(u32, u32)> = edges
            .iter()
            .copied()
            .filter(|(a, b)| !edges.contains(&(*b, *a)))
            .collect();
        let axes = principal_axes(mesh, face, &border_edges);
        let to_2d = |p: &Point3<f64>| {
            let d = p - origin;
            Point2::new(d.dot(&axes[0]), d.dot(&axes[1]))
        };
        let triangles = face
            .triangles
            .iter()
            .map(|&t| mesh.corners(t).map(|p| to_2d(&p)))
            .collect();
        let border = border_edges
            .iter()
            .map(|&(a, b)| {
                [
                    to_2d(&mesh.vertices[a as usize]),
                    to_2d(&mesh.vertices[b as usize]),
                ]
            })
            .collect();
        Self {
            origin,
            axes,
            triangles,
            border,
        }
    }

    /// Grid points over the face's bounding box, centred on the box.
    fn grid(&self, step: f64) -> Vec<Point2<f64>> {
        let (mut lo, mut hi) = (
            Point2::new(f64::INFINITY, f64::INFINITY),
            Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for p in self.triangles.iter().flatten() {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let center = Point2::from((lo.coords + hi.coords) / 2.0);
        let half_counts = ((hi - lo) / (2.0 * step)).map(|v| (v + 1e-9).floor() as i64);
        let mut out = Vec::new();
        for i in -half_counts.x..=half_counts.x {
            for j in -half_counts.y..=half_counts.y {
                out.push(center + nalgebra::Vector2::new(i as f64, j as f64) * step);
            }
        }
        out
    }

    fn contains(&self, p: &Point2<f64>) -> bool {
        self.triangles
            .iter()
            .any(|[a, b, c]| barycentric(p, a, b, c).iter().all(|w| *w >= -1e-12))
    }

    fn border_distance(&self, p: &Point2<f64>) -> f64 {
        self.border
            .iter()
            .map(|[a, b]| distance_to_segment(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    fn lift(&self, p: &Point2<f64>) -> Point3<f64> {
        self.origin + self.axes[0] * p.x + self.axes[1] * p.y
    }
}

/// The direction of the face's longest border edge. Edges of one length (a square's four
/// sides) are told apart by their direction, not by their vertex numbers, so any
/// triangulation and vertex order of the same face gives the same side.
fn longest_side(mesh: &TriMesh, border: &[(u32, u32)]) -> Option<Vector3<f64>> {
    let side = |&(a, b): &(u32, u32)| mesh.vertices[b as usize] - mesh.vertices[a as usize];
    let longest = border.iter().map(|e| side(e).norm()).fold(0.0, f64::max);
    border
        .iter()
        .map(side)
        .filter(|d| d.norm() >= longest * (1.0 - 1e-9))
        .map(|d| {
            // A side and its reverse are one axis: keep the sign whose first clear
            // component is positive.
            let unit = d / d.norm();
            let sign = unit
                .iter()
                .find(|c| c.abs() > 1e-9)
                .map_or(1.0, |c| c.signum());
            unit * sign
        })
        .min_by_key(|u| [u.x, u.y, u.z].map(|v| (v * 1e9).round() as i64))
}

/// The face's two in-plane principal axes. When they are ambiguous (a square face), the
/// longest border edge gives the first, so grids follow the face's sides.
fn principal_axes(mesh: &TriMesh, face: &Face, border: &[(u32, u32)]) -> [Vector3<f64>; 2] {
    let points: Vec<Point3<f64>> = border
        .iter()
        .map(|&(a, _)| mesh.vertices[a as usize])
        .collect();
    let mean = points.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / points.len() as f64;
    let covariance = points.iter().fold(Matrix3::zeros(), |s, p| {
        let d = p.coords - mean;
        s + d * d.transpose()
    });
    let eigen = SymmetricEigen::new(covariance);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    let (l0, l1) = (eigen.eigenvalues[order[0]], eigen.eigenvalues[order[1]]);
    let mut first: Vector3<f64> = eigen.eigenvectors.column(order[0]).into_owned();
    if (l0 - l1).abs() <= 0.01 * l0.abs()
        && let Some(side) = longest_side(mesh, border)
    {
        first = side;
    }
    // Exactly in the plane, then the second axis completes a right-handed frame.
    let first = (first - face.normal * first.dot(&face.normal)).normalize();
    [first, face.normal.cross(&first)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{BoxUnion, faces};

    #[test]
    fn a_30mm_cube_face_gets_a_5_by_5_grid() {
        let mesh = BoxUnion::from_cells(&[[0, 0, 0]], 0.03).boundary_mesh();
        let faces = faces(&mesh);
        let samples = surface_samples(&mesh, &faces, 0.005, 0.005);
        assert_eq!(samples.len(), 6 * 25);
        for s in &samples {
            let face = &faces[s.face];
            assert!((face.normal.dot(&s.point.coords) - face.offset).abs() < 1e-12);
            // At least 5 mm from every cube edge on its face.
            let inside = s
                .point
                .coords
                .iter()
                .filter(|c| (0.005 - 1e-12..=0.025 + 1e-12).contains(*c))
                .count();
            assert!(inside >= 2, "{}", s.point);
        }
    }

    #[test]
    fn a_larger_margin_drops_more_samples() {
        let mesh = BoxUnion::from_cells(&[[0, 0, 0]], 0.03).boundary_mesh();
        let faces = faces(&mesh);
        // 10 mm keeps the 3 × 3 inner points; just over 10 mm only the centre.
        assert_eq!(surface_samples(&mesh, &faces, 0.005, 0.010).len(), 6 * 9);
        assert_eq!(surface_samples(&mesh, &faces, 0.005, 0.0101).len(), 6);
    }
}
