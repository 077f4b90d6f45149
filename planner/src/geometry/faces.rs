//! Coplanar facet groups ("faces") of a mesh: connected triangles in one plane.

use std::collections::HashMap;

use nalgebra::{Point3, Vector3};

use super::TriMesh;

/// Normals closer than this (rad) count as parallel.
const PLANE_ANGLE_TOLERANCE: f64 = 1e-6;
/// Plane offsets closer than this (m) count as the same plane.
const PLANE_OFFSET_TOLERANCE_M: f64 = 1e-9;

/// A planar face of a mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Face {
    /// Triangles of the mesh in this face.
    pub triangles: Vec<usize>,
    /// Outward unit normal.
    pub normal: Vector3<f64>,
    /// Plane offset: points p of the face satisfy normal · p = offset.
    pub offset: f64,
    pub area_m2: f64,
    pub centroid: Point3<f64>,
}

/// Groups triangles into faces: same plane and connected through shared edges.
pub fn faces(mesh: &TriMesh) -> Vec<Face> {
    let n = mesh.triangles.len();
    let normals: Vec<Vector3<f64>> = (0..n).map(|t| mesh.normal(t)).collect();
    let offsets: Vec<f64> = (0..n)
        .map(|t| normals[t].dot(&mesh.corners(t)[0].coords))
        .collect();
    let coplanar = |a: usize, b: usize| {
        normals[a].dot(&normals[b]) >= PLANE_ANGLE_TOLERANCE.cos()
            && (offsets[a] - offsets[b]).abs() <= PLANE_OFFSET_TOLERANCE_M
    };

    let mut edge_owner: HashMap<(u32, u32), usize> = HashMap::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            edge_owner.insert((tri[k], tri[(k + 1) % 3]), t);
        }
    }
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            if let Some(&other) = edge_owner.get(&(tri[(k + 1) % 3], tri[k]))
                && coplanar(t, other)
            {
                let (a, b) = (root(&mut parent, t), root(&mut parent, other));
                parent[a] = b;
            }
        }
    }

    let mut groups: HashMap<usize, Vec<usize>> = HashMap::new();
    for t in 0..n {
        let r = root(&mut parent, t);
        groups.entry(r).or_default().push(t);
    }
    let mut out: Vec<Face> = groups
        .into_values()
        .map(|triangles| {
            let mut area = 0.0;
            let mut moment = Vector3::zeros();
            let mut normal = Vector3::zeros();
            for &t in &triangles {
                let [a, b, c] = mesh.corners(t);
                let scaled = mesh.scaled_normal(t);
                let tri_area = scaled.norm() / 2.0;
                area += tri_area;
                moment += tri_area * (a.coords + b.coords + c.coords) / 3.0;
                normal += scaled;
            }
            let normal = normal.normalize();
            let centroid = Point3::from(moment / area);
            Face {
                offset: normal.dot(&centroid.coords),
                triangles,
                normal,
                area_m2: area,
                centroid,
            }
        })
        .collect();
    // Deterministic order: by normal, then offset, then centroid, each to 1e-9 (m or
    // unit), so the same shape triangulated differently lists its faces in the same order
    // although its sums differ in the last bits.
    let key = |f: &Face| -> [i64; 7] {
        [
            f.normal.x,
            f.normal.y,
            f.normal.z,
            f.offset,
            f.centroid.x,
            f.centroid.y,
            f.centroid.z,
        ]
        .map(|v| (v * 1e9).round() as i64)
    };
    out.sort_by_key(key);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::BoxUnion;

    #[test]
    fn a_cube_has_six_faces_of_equal_area() {
        let mesh = BoxUnion::from_cells(&[[0, 0, 0]], 0.03).boundary_mesh();
        let faces = faces(&mesh);
        assert_eq!(faces.len(), 6);
        for f in &faces {
            assert!((f.area_m2 - 0.0009).abs() < 1e-15);
        }
    }

    #[test]
    fn an_l_has_eight_faces() {
        // Flat L of three cubes: top and bottom L-shaped faces plus six side rectangles.
        let mesh = BoxUnion::from_cells(&[[0, 0, 0], [1, 0, 0], [0, 1, 0]], 0.03).boundary_mesh();
        assert_eq!(faces(&mesh).len(), 8);
    }
}
