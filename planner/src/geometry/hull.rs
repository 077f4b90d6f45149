//! The convex hull of a part with coplanar hull triangles merged into facets.

use nalgebra::{Point2, Point3, Vector3};

use super::{TriMesh, polygon};
use crate::collision::convex_hull_triangles;

/// Vertices within this distance of a facet plane lie on it (m).
const ON_PLANE_M: f64 = 1e-9;

/// A planar facet of the hull.
#[derive(Debug, Clone, PartialEq)]
pub struct HullFacet {
    /// Outward unit normal.
    pub normal: Vector3<f64>,
    /// normal · p = offset on the facet.
    pub offset: f64,
    /// Mesh vertex indices of the facet polygon, counter-clockwise seen from outside.
    pub polygon: Vec<usize>,
}

/// Hull facets and edges, indexing the mesh's vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexHull {
    pub facets: Vec<HullFacet>,
    /// Undirected facet-polygon edges (vertex index pairs, smaller first), each once.
    pub edges: Vec<[usize; 2]>,
}

impl HullFacet {
    /// An orthonormal basis (u, w) of the facet plane with u × w = normal.
    pub fn basis(&self) -> (Vector3<f64>, Vector3<f64>) {
        let helper = if self.normal.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let u = self.normal.cross(&helper).normalize();
        (u, self.normal.cross(&u))
    }

    /// `p` in the facet's plane coordinates.
    pub fn project(&self, p: &Point3<f64>) -> Point2<f64> {
        let (u, w) = self.basis();
        Point2::new(p.coords.dot(&u), p.coords.dot(&w))
    }
}

impl ConvexHull {
    /// The hull of a mesh's vertices; `None` when they span no volume.
    pub fn of(mesh: &TriMesh) -> Option<Self> {
        let points = &mesh.vertices;
        let mut triangles = convex_hull_triangles(points)?;
        let area = |t: &[usize; 3]| {
            (points[t[1]] - points[t[0]])
                .cross(&(points[t[2]] - points[t[0]]))
                .norm()
        };
        // Largest first: a facet's plane comes from its best-conditioned triangle, and
        // slivers join the facet whose plane they lie in.
        triangles.sort_by(|a, b| area(b).total_cmp(&area(a)));
        let mut facets: Vec<HullFacet> = Vec::new();
        for t in &triangles {
            let normal = (points[t[1]] - points[t[0]]).cross(&(points[t[2]] - points[t[0]]));
            if normal.norm() == 0.0 {
                continue;
            }
            let normal = normal.normalize();
            let on = |f: &HullFacet| {
                f.normal.dot(&normal) > 0.99
                    && t.iter()
                        .all(|&i| (f.normal.dot(&points[i].coords) - f.offset).abs() <= ON_PLANE_M)
            };
            if facets.iter().any(on) {
                continue;
            }
            // parry builds the hull in f32; a sliver of nearly collinear points can carry a
            // plane that cuts through the part. A facet has every point on its inner side.
            let offset = normal.dot(&points[t[0]].coords);
            if points
                .iter()
                .any(|p| normal.dot(&p.coords) - offset > ON_PLANE_M)
            {
                continue;
            }
            facets.push(HullFacet {
                normal,
                offset,
                polygon: Vec::new(),
            });
        }
        for facet in &mut facets {
            let on_plane: Vec<usize> = (0..points.len())
                .filter(|&i| {
                    (facet.normal.dot(&points[i].coords) - facet.offset).abs() <= ON_PLANE_M
                })
                .collect();
            let projected: Vec<Point2<f64>> = on_plane
                .iter()
                .map(|&i| facet.project(&points[i]))
                .collect();
            facet.polygon = polygon::convex_hull(&projected, 1e-12)
                .into_iter()
                .map(|k| on_plane[k])
                .collect();
        }
        facets.retain(|f| f.polygon.len() >= 3);
        let mut edges: Vec<[usize; 2]> = facets
            .iter()
            .flat_map(|f| {
                let n = f.polygon.len();
                (0..n).map(move |i| {
                    let (a, b) = (f.polygon[i], f.polygon[(i + 1) % n]);
                    [a.min(b), a.max(b)]
                })
            })
            .collect();
        edges.sort_unstable();
        edges.dedup();
        Some(Self { facets, edges })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::BoxUnion;

    #[test]
    fn every_facet_has_the_whole_part_behind_it_at_every_scale() {
        // Scaling is a similarity: the facet count must not change with it. At 150 %, f32
        // slivers of parry's hull once added facets through the part's interior.
        for name in crate::object::catalogue::NAMES {
            let count = |scale: f64| {
                let object = crate::object::ObjectModel::load(name, scale).unwrap();
                for f in &object.hull.facets {
                    for v in &object.mesh.vertices {
                        let out = f.normal.dot(&v.coords) - f.offset;
                        assert!(
                            out <= ON_PLANE_M,
                            "{name} at {scale}: a vertex {out} m outside"
                        );
                    }
                }
                object.hull.facets.len()
            };
            let reference = count(1.0);
            for scale in [0.8, 1.2, 1.5, 1.8, 2.5] {
                assert_eq!(count(scale), reference, "{name} at {scale}");
            }
        }
    }

    #[test]
    fn a_cube_hull_has_six_square_facets_and_twelve_edges() {
        let mesh = BoxUnion::from_cells(&[[0, 0, 0]], 0.03).boundary_mesh();
        let hull = ConvexHull::of(&mesh).unwrap();
        assert_eq!(hull.facets.len(), 6);
        assert!(hull.facets.iter().all(|f| f.polygon.len() == 4));
        assert_eq!(hull.edges.len(), 12);
    }

    #[test]
    fn an_l_hull_has_a_slanted_facet() {
        let mesh = BoxUnion::from_cells(
            &[[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 0, 1], [0, 0, 2]],
            0.03,
        )
        .boundary_mesh();
        let hull = ConvexHull::of(&mesh).unwrap();
        // A prism over the L's convex outline: two pentagon-free sides (y = 0, y = 3 cm)
        // with 5-gon outlines, plus 5 rectangles, one of them slanted.
        assert_eq!(hull.facets.len(), 7);
        assert_eq!(
            hull.facets
                .iter()
                .filter(|f| f.normal.x > 0.1 && f.normal.z > 0.1)
                .count(),
            1
        );
    }
}
