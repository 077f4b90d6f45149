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
    /// Facet-polygon edges (vertex index pairs), each once, from the corner lower in
    /// (x, y, z) to the higher, ordered by their corners.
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

/// The mesh's points in a tree of boxes, for the two questions a hull facet asks of every
/// point: how far out does any reach along a normal, and which lie on a plane. Each takes
/// about logarithmic time where a scan takes linear, so a hull of many facets is not
/// quadratic in the mesh.
struct PointTree<'a> {
    points: &'a [Point3<f64>],
    order: Vec<usize>,
    nodes: Vec<PointNode>,
}

/// A box of points: a leaf holds `count` of the tree's order from `first`; an inner node
/// has count 0, its left child next and its right child at `right`.
#[derive(Clone, Copy)]
struct PointNode {
    lo: Point3<f64>,
    hi: Point3<f64>,
    first: usize,
    count: usize,
    right: usize,
}

impl<'a> PointTree<'a> {
    fn new(points: &'a [Point3<f64>]) -> Self {
        let mut tree = PointTree {
            points,
            order: (0..points.len()).collect(),
            nodes: Vec::new(),
        };
        let mut order = std::mem::take(&mut tree.order);
        tree.build(&mut order, 0);
        tree.order = order;
        tree
    }

    fn build(&mut self, items: &mut [usize], first: usize) -> usize {
        let (mut lo, mut hi) = (self.points[items[0]], self.points[items[0]]);
        for &i in &items[1..] {
            lo = lo.inf(&self.points[i]);
            hi = hi.sup(&self.points[i]);
        }
        let index = self.nodes.len();
        self.nodes.push(PointNode {
            lo,
            hi,
            first,
            count: items.len(),
            right: 0,
        });
        if items.len() > 8 {
            let size = hi - lo;
            let axis = (0..3)
                .max_by(|&a, &b| size[a].total_cmp(&size[b]))
                .unwrap_or(0);
            let mid = items.len() / 2;
            let points = self.points;
            items.select_nth_unstable_by(mid, |&a, &b| points[a][axis].total_cmp(&points[b][axis]));
            let (left, right) = items.split_at_mut(mid);
            self.build(left, first);
            let r = self.build(right, first + mid);
            self.nodes[index].count = 0;
            self.nodes[index].right = r;
        }
        index
    }

    /// The largest `normal · p` a box's points can have.
    fn reach(normal: &Vector3<f64>, lo: &Point3<f64>, hi: &Point3<f64>) -> f64 {
        (0..3)
            .map(|i| (normal[i] * lo[i]).max(normal[i] * hi[i]))
            .sum()
    }

    /// Calls `f` with every point of a leaf whose box reaches `above` along `normal`,
    /// until it returns true.
    fn visit(&self, normal: &Vector3<f64>, above: f64, f: &mut dyn FnMut(usize) -> bool) {
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let PointNode {
                lo,
                hi,
                first,
                count,
                right,
            } = self.nodes[n];
            if Self::reach(normal, &lo, &hi) < above {
                continue;
            }
            if count == 0 {
                stack.push(right);
                stack.push(n + 1);
            } else if self.order[first..first + count].iter().any(|&i| f(i)) {
                return;
            }
        }
    }

    /// Whether some point lies beyond `level` along `normal` (`normal · p > level`).
    fn any_beyond(&self, normal: &Vector3<f64>, level: f64) -> bool {
        let mut found = false;
        self.visit(normal, level, &mut |i| {
            found = normal.dot(&self.points[i].coords) > level;
            found
        });
        found
    }

    /// The points within `tolerance` of the plane `normal · p = offset`, none being
    /// farther out, in index order.
    fn on_plane(&self, normal: &Vector3<f64>, offset: f64, tolerance: f64) -> Vec<usize> {
        let mut out = Vec::new();
        self.visit(normal, offset - tolerance, &mut |i| {
            if (normal.dot(&self.points[i].coords) - offset).abs() <= tolerance {
                out.push(i);
            }
            false
        });
        out.sort_unstable();
        out
    }
}

impl ConvexHull {
    /// The hull of a mesh's vertices; `None` when they span no volume.
    pub fn of(mesh: &TriMesh) -> Option<Self> {
        let points = &mesh.vertices;
        let triangles = convex_hull_triangles(points)?;
        let tree = PointTree::new(points);
        let mut facets = grow_facets(points, &triangles, &tree);
        outline_facets(&mut facets, points, &tree);
        let edges = hull_edges(&facets, points);
        Some(Self { facets, edges })
    }
}

/// The hull's facets from its triangles: each plane from its largest triangle, grown over
/// the neighbouring triangles in it; a plane with a point beyond it is no facet.
fn grow_facets(
    points: &[Point3<f64>],
    triangles: &[[usize; 3]],
    tree: &PointTree,
) -> Vec<HullFacet> {
    let area = |t: &[usize; 3]| {
        (points[t[1]] - points[t[0]])
            .cross(&(points[t[2]] - points[t[0]]))
            .norm()
    };
    let mut neighbours: std::collections::HashMap<(usize, usize), Vec<usize>> =
        std::collections::HashMap::with_capacity(3 * triangles.len());
    for (k, t) in triangles.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            neighbours.entry((a.min(b), a.max(b))).or_default().push(k);
        }
    }
    // Largest first: a facet's plane comes from its best-conditioned triangle, and
    // grows over the neighbouring triangles (slivers too) that lie in that plane.
    let mut order: Vec<usize> = (0..triangles.len()).collect();
    order.sort_by(|&a, &b| area(&triangles[b]).total_cmp(&area(&triangles[a])));
    let mut assigned = vec![false; triangles.len()];
    let mut facets: Vec<HullFacet> = Vec::new();
    for &k in &order {
        let t = triangles[k];
        if assigned[k] {
            continue;
        }
        let normal = (points[t[1]] - points[t[0]]).cross(&(points[t[2]] - points[t[0]]));
        if normal.norm() == 0.0 {
            continue;
        }
        let normal = normal.normalize();
        let offset = normal.dot(&points[t[0]].coords);
        // parry builds the hull in f32; a sliver of nearly collinear points can carry a
        // plane that cuts through the part. A facet has every point on its inner side.
        if tree.any_beyond(&normal, offset + ON_PLANE_M) {
            continue;
        }
        let lies_in = |u: &[usize; 3]| {
            let n = (points[u[1]] - points[u[0]]).cross(&(points[u[2]] - points[u[0]]));
            (n.norm() == 0.0 || n.normalize().dot(&normal) > 0.99)
                && u.iter()
                    .all(|&i| (normal.dot(&points[i].coords) - offset).abs() <= ON_PLANE_M)
        };
        assigned[k] = true;
        let mut stack = vec![k];
        while let Some(u) = stack.pop() {
            let tu = triangles[u];
            for e in 0..3 {
                let (a, b) = (tu[e], tu[(e + 1) % 3]);
                for &v in &neighbours[&(a.min(b), a.max(b))] {
                    if !assigned[v] && lies_in(&triangles[v]) {
                        assigned[v] = true;
                        stack.push(v);
                    }
                }
            }
        }
        facets.push(HullFacet {
            normal,
            offset,
            polygon: Vec::new(),
        });
    }
    facets
}

/// Each facet's polygon (the hull of the points on its plane), facets without one or
/// reached twice dropped, the rest in placement order.
fn outline_facets(facets: &mut Vec<HullFacet>, points: &[Point3<f64>], tree: &PointTree) {
    for facet in facets.iter_mut() {
        let on_plane = tree.on_plane(&facet.normal, facet.offset, ON_PLANE_M);
        // On a 1e-12 m grid: the same facet of a differently triangulated (or ordered)
        // mesh, whose plane differs in the last bits, then starts its polygon at the
        // same corner, so its placement's frame is the same.
        let projected: Vec<Point2<f64>> = on_plane
            .iter()
            .map(|&i| facet.project(&points[i]).map(|c| (c * 1e12).round() / 1e12))
            .collect();
        facet.polygon = polygon::convex_hull(&projected, 1e-12)
            .into_iter()
            .map(|k| on_plane[k])
            .collect();
    }
    facets.retain(|f| f.polygon.len() >= 3);
    // A plane reached twice (its triangles met only through ones taken first) is one
    // facet: the same corners.
    let mut seen = std::collections::HashSet::new();
    facets.retain(|f| {
        let mut corners = f.polygon.clone();
        corners.sort_unstable();
        seen.insert(corners)
    });
    // Placement ids follow the facets: largest first (placement 0 is the broadest
    // base), equal ones by their planes, not by how the hull's triangles came.
    facets.sort_by_cached_key(|f| {
        let corners: Vec<Point2<f64>> = f.polygon.iter().map(|&i| f.project(&points[i])).collect();
        let area = polygon::area(&corners);
        [-area * 1e6, f.normal.x, f.normal.y, f.normal.z, f.offset]
            .map(|v| (v * 1e9).round() as i64)
    });
}

/// The hull's edges, each once.
fn hull_edges(facets: &[HullFacet], points: &[Point3<f64>]) -> Vec<[usize; 2]> {
    // Each edge from its lower corner to its higher (by coordinates, to 1e-12 m), in
    // that order: pin placements follow the edges, and their frames run along them.
    let corner = |i: usize| points[i].coords.map(|c| (c * 1e12).round() as i64);
    let key = |i: usize| {
        let c = corner(i);
        [c.x, c.y, c.z]
    };
    let mut edges: Vec<[usize; 2]> = facets
        .iter()
        .flat_map(|f| {
            let n = f.polygon.len();
            (0..n).map(move |i| (f.polygon[i], f.polygon[(i + 1) % n]))
        })
        .map(|(a, b)| if key(a) <= key(b) { [a, b] } else { [b, a] })
        .collect();
    edges.sort_by_key(|&[a, b]| (key(a), key(b)));
    edges.dedup();
    edges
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
