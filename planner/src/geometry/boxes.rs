//! Unions of axis-aligned boxes and their exact boundary meshes.
//!
//! The box corners define a rectilinear grid; a grid cell is solid when some box contains
//! it, and the boundary is every cell face between a solid and an empty cell. All faces
//! lie on grid nodes, so the mesh has no T-junctions and is exactly closed: no mesh
//! boolean library is needed.

use std::collections::HashMap;

use nalgebra::Point3;

use super::TriMesh;

/// A union of axis-aligned boxes, each given by its min and max corner (m).
#[derive(Debug, Clone, PartialEq)]
pub struct BoxUnion {
    pub boxes: Vec<(Point3<f64>, Point3<f64>)>,
}

impl BoxUnion {
    /// Cubes of edge `size_m` at integer grid cells: cell (i, j, k) spans
    /// [i, i+1]×[j, j+1]×[k, k+1]·size.
    pub fn from_cells(cells: &[[i32; 3]], size_m: f64) -> Self {
        let boxes = cells
            .iter()
            .map(|c| {
                let lo = Point3::new(c[0] as f64, c[1] as f64, c[2] as f64) * size_m;
                (lo, lo + nalgebra::Vector3::repeat(size_m))
            })
            .collect();
        Self { boxes }
    }

    /// The closed, outward-wound boundary mesh of the union.
    pub fn boundary_mesh(&self) -> TriMesh {
        let axes: [Vec<f64>; 3] = std::array::from_fn(|a| {
            let mut v: Vec<f64> = self
                .boxes
                .iter()
                .flat_map(|(lo, hi)| [lo[a], hi[a]])
                .collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        });
        let dims = [axes[0].len() - 1, axes[1].len() - 1, axes[2].len() - 1];
        let solid = |c: [isize; 3]| -> bool {
            if (0..3).any(|a| c[a] < 0 || c[a] as usize >= dims[a]) {
                return false;
            }
            let mid: [f64; 3] = std::array::from_fn(|a| {
                (axes[a][c[a] as usize] + axes[a][c[a] as usize + 1]) / 2.0
            });
            self.boxes
                .iter()
                .any(|(lo, hi)| (0..3).all(|a| lo[a] < mid[a] && mid[a] < hi[a]))
        };

        let mut mesh = TriMesh {
            vertices: Vec::new(),
            triangles: Vec::new(),
        };
        let mut node_index: HashMap<[usize; 3], u32> = HashMap::new();
        let mut node = |n: [usize; 3], mesh: &mut TriMesh| -> u32 {
            *node_index.entry(n).or_insert_with(|| {
                mesh.vertices
                    .push(Point3::new(axes[0][n[0]], axes[1][n[1]], axes[2][n[2]]));
                (mesh.vertices.len() - 1) as u32
            })
        };
        for i in 0..dims[0] {
            for j in 0..dims[1] {
                for k in 0..dims[2] {
                    let cell = [i as isize, j as isize, k as isize];
                    if !solid(cell) {
                        continue;
                    }
                    for axis in 0..3 {
                        for positive in [false, true] {
                            let mut neighbour = cell;
                            neighbour[axis] += if positive { 1 } else { -1 };
                            if solid(neighbour) {
                                continue;
                            }
                            let quad = face_nodes([i, j, k], axis, positive);
                            let ids = quad.map(|n| node(n, &mut mesh));
                            mesh.triangles.push([ids[0], ids[1], ids[2]]);
                            mesh.triangles.push([ids[0], ids[2], ids[3]]);
                        }
                    }
                }
            }
        }
        mesh
    }
}

/// Grid nodes of one cell face, counter-clockwise seen from outside.
fn face_nodes(cell: [usize; 3], axis: usize, positive: bool) -> [[usize; 3]; 4] {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let at = |du: usize, dv: usize| {
        let mut n = cell;
        n[axis] += positive as usize;
        n[u] += du;
        n[v] += dv;
        n
    };
    // (u, v) is a right-handed pair with the axis, so this order faces +axis.
    let quad = [at(0, 0), at(1, 0), at(1, 1), at(0, 1)];
    if positive {
        quad
    } else {
        [quad[0], quad[3], quad[2], quad[1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_cube_is_closed_with_exact_volume_and_centre() {
        let mut mesh = BoxUnion::from_cells(&[[0, 0, 0]], 0.03).boundary_mesh();
        assert_eq!(mesh.triangles.len(), 12);
        assert_eq!(mesh.vertices.len(), 8);
        mesh.validate_closed().unwrap();
        assert!((mesh.volume() - 0.03f64.powi(3)).abs() < 1e-15);
        assert!((mesh.center_of_mass() - Point3::new(0.015, 0.015, 0.015)).norm() < 1e-12);
    }

    #[test]
    fn touching_cubes_share_no_inner_faces() {
        let mesh = BoxUnion::from_cells(&[[0, 0, 0], [1, 0, 0]], 0.03).boundary_mesh();
        // A 2×1×1 bar: 10 unit squares of surface.
        assert_eq!(mesh.triangles.len(), 20);
    }

    #[test]
    fn solid_centre_of_mass_differs_from_vertex_mean() {
        // An L: the vertex mean is pulled by the many vertices of the corner.
        let mesh = BoxUnion::from_cells(
            &[[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 0, 1], [0, 0, 2]],
            0.03,
        )
        .boundary_mesh();
        let com = mesh.center_of_mass();
        // Five cubes: x̄ = (0.5 + 1.5 + 2.5 + 0.5 + 0.5)/5 · 3 cm.
        assert!(
            (com.x - 0.033).abs() < 1e-12 && (com.z - 0.033).abs() < 1e-12,
            "{com}"
        );
    }
}
