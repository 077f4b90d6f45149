//! The solid a closed triangle mesh bounds, queried exactly in f64: against the boxes,
//! cylinders and balls of the hand, the robot and the fixtures, against points (inside or
//! not) and along rays (the pin). A built-in part and a user's mesh are both this, so the
//! same shape gives the same answers whatever its triangulation.
//!
//! A primitive meets the solid when it crosses a triangle (separating-axis tests for a
//! box, a slab clip and a disk for a cylinder, the closest point for a ball) or, crossing
//! none, when one lies wholly inside the other: the primitive's centre inside the mesh
//! (ray parity) or a mesh vertex inside the primitive. A bounding-volume tree over the
//! triangles keeps each query to the triangles near the primitive.

use nalgebra::{Isometry3, Point3, Vector3};

use gaps::ray_triangle;
use primitives::Aabb;
pub use primitives::Convex;

mod gaps;
mod primitives;

/// One node of the triangle tree: a leaf holds `count` triangles from `first` in the
/// tree's order; an inner node's children follow it at `node + 1` and `right`.
#[derive(Debug, Clone, Copy)]
struct Node {
    bounds: Aabb,
    first: u32,
    count: u32,
    right: u32,
}

const LEAF_SIZE: usize = 4;

/// A closed, outward-oriented triangle mesh as a solid.
#[derive(Debug, Clone)]
pub struct SolidMesh {
    vertices: Vec<Point3<f64>>,
    /// Triangles in the tree's order.
    triangles: Vec<[u32; 3]>,
    nodes: Vec<Node>,
    /// The same solid as a union of axis-aligned boxes, where it is one (a built-in
    /// part): boxes and balls are answered against them, a box by its 15 separating
    /// axes, with the triangles' verdicts in fewer tests.
    boxes: Option<Vec<Aabb>>,
}

impl SolidMesh {
    /// The solid of a mesh already checked closed and oriented; `None` without triangles.
    pub fn new(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> Option<Self> {
        if triangles.is_empty() {
            return None;
        }
        let mut mesh = SolidMesh {
            vertices: vertices.to_vec(),
            triangles: triangles.to_vec(),
            nodes: Vec::with_capacity(2 * triangles.len() / LEAF_SIZE + 1),
            boxes: None,
        };
        let mut order: Vec<(Point3<f64>, Aabb, [u32; 3])> = triangles
            .iter()
            .map(|t| {
                let c = mesh.corners(t);
                let b = Aabb::of(&c);
                (nalgebra::center(&b.lo, &b.hi), b, *t)
            })
            .collect();
        mesh.build(&mut order, 0);
        mesh.triangles = order.into_iter().map(|(_, _, t)| t).collect();
        Some(mesh)
    }

    /// The same solid, answered as the union of `boxes` (min, max corners in the mesh's
    /// frame) where a query allows: the caller vouches that the mesh bounds exactly
    /// their union.
    pub fn with_boxes(mut self, boxes: &[(Point3<f64>, Point3<f64>)]) -> Self {
        self.boxes = (!boxes.is_empty()).then(|| {
            boxes
                .iter()
                .map(|(lo, hi)| Aabb { lo: *lo, hi: *hi })
                .collect()
        });
        self
    }

    /// The box union's answer for `primitive`, where it has one (boxes and balls): the
    /// smallest lower bound of the distance to a box, at most `cap`; 0 when one is met.
    fn union_gap(&self, primitive: &Convex, cap: f64) -> Option<f64> {
        let boxes = self.boxes.as_ref()?;
        if matches!(primitive, Convex::Cylinder { .. }) {
            return None;
        }
        let bounds = primitive.bounds();
        let mut best = cap;
        for b in boxes {
            if b.gap(&bounds) >= best {
                continue;
            }
            best = best.min(primitive.gap_to_box(b, best));
            if best <= 0.0 {
                return Some(0.0);
            }
        }
        Some(best)
    }

    /// Builds the subtree over `items` (starting at triangle `first`); returns its index.
    fn build(&mut self, items: &mut [(Point3<f64>, Aabb, [u32; 3])], first: usize) -> usize {
        let bounds = items[1..]
            .iter()
            .fold(items[0].1, |b, (_, tb, _)| b.join(tb));
        let index = self.nodes.len();
        self.nodes.push(Node {
            bounds,
            first: first as u32,
            count: items.len() as u32,
            right: 0,
        });
        if items.len() > LEAF_SIZE {
            // Split at the median centre along the widest axis.
            let size = bounds.hi - bounds.lo;
            let axis = (0..3)
                .max_by(|&a, &b| size[a].total_cmp(&size[b]))
                .unwrap_or(0);
            let mid = items.len() / 2;
            items.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
            let (left, right) = items.split_at_mut(mid);
            self.build(left, first);
            let r = self.build(right, first + mid);
            self.nodes[index].count = 0;
            self.nodes[index].right = r as u32;
        }
        index
    }

    fn corners(&self, t: &[u32; 3]) -> [Point3<f64>; 3] {
        t.map(|i| self.vertices[i as usize])
    }

    /// Calls `leaf` with every triangle in a leaf that `enter` admits, until it says stop.
    fn walk(
        &self,
        enter: &mut dyn FnMut(&Aabb) -> bool,
        leaf: &mut dyn FnMut(&[Point3<f64>; 3]) -> bool,
    ) {
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let node = self.nodes[n];
            if !enter(&node.bounds) {
                continue;
            }
            if node.count == 0 {
                stack.push(node.right as usize);
                stack.push(n + 1);
                continue;
            }
            let range = node.first as usize..(node.first + node.count) as usize;
            for t in &self.triangles[range] {
                if leaf(&self.corners(t)) {
                    return;
                }
            }
        }
    }

    /// World bounds (min, max) of the solid placed at `at`.
    pub fn bounds_at(&self, at: &Isometry3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let b = self.nodes[0].bounds;
        let corners: Vec<Point3<f64>> = (0..8)
            .map(|k| {
                at * Point3::new(
                    if k & 1 == 0 { b.lo.x } else { b.hi.x },
                    if k & 2 == 0 { b.lo.y } else { b.hi.y },
                    if k & 4 == 0 { b.lo.z } else { b.hi.z },
                )
            })
            .collect();
        let world = Aabb::of(&corners);
        (world.lo.coords, world.hi.coords)
    }

    /// Whether `p` lies inside the solid (on the surface counts as either).
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        // Crossings of a ray whose direction no axis-aligned face or edge of a part is
        // likely to contain; an odd count is inside.
        let dir = Vector3::new(0.5431, 0.6197, 0.5664).normalize();
        let far = 1e3;
        let mut crossings = 0usize;
        self.walk(&mut |b| b.ray_span(p, &dir, far).is_some(), &mut |t| {
            if ray_triangle(p, &dir, t).is_some_and(|s| s > 0.0) {
                crossings += 1;
            }
            false
        });
        crossings % 2 == 1
    }

    /// Whether `primitive` shares a point with the solid.
    pub fn intersects(&self, primitive: &Convex) -> bool {
        match self.union_gap(primitive, f64::MIN_POSITIVE) {
            Some(gap) => gap <= 0.0,
            None => self.intersects_triangles(primitive),
        }
    }

    /// [`SolidMesh::intersects`] from the triangles, whatever the solid.
    fn intersects_triangles(&self, primitive: &Convex) -> bool {
        let bounds = primitive.bounds();
        if self.nodes[0].bounds.gap(&bounds) > 0.0 {
            return false;
        }
        let mut hit = false;
        self.walk(&mut |b| b.gap(&bounds) <= 0.0, &mut |t| {
            hit = primitive.gap_to(t, f64::MIN_POSITIVE) <= 0.0;
            hit
        });
        hit || self.wholly_inside_one_another(primitive, &bounds)
    }

    /// With no triangle crossed: whether the primitive lies inside the solid or the solid
    /// inside the primitive. Each needs a point inside the other's bounds first, which
    /// the queries near but clear of the part (most of them) fail at once.
    fn wholly_inside_one_another(&self, primitive: &Convex, bounds: &Aabb) -> bool {
        let root = self.nodes[0].bounds;
        let inside_bounds =
            |b: &Aabb, p: &Point3<f64>| (0..3).all(|i| b.lo[i] <= p[i] && p[i] <= b.hi[i]);
        let center = primitive.center();
        (inside_bounds(&root, &center) && self.contains(&center))
            || (inside_bounds(bounds, &self.vertices[0]) && primitive.contains(&self.vertices[0]))
    }

    /// A lower bound of the distance from `primitive` to the solid, at most `cap` (m):
    /// 0 when they meet. Nodes are opened nearest first, so the bound is found after a
    /// few leaves and the rest are pruned by their boxes' gaps.
    pub fn distance(&self, primitive: &Convex, cap: f64) -> f64 {
        self.union_gap(primitive, cap)
            .unwrap_or_else(|| self.distance_triangles(primitive, cap))
    }

    /// [`SolidMesh::distance`] from the triangles, whatever the solid.
    fn distance_triangles(&self, primitive: &Convex, cap: f64) -> f64 {
        use std::cmp::Reverse;
        use std::collections::BinaryHeap;
        let bounds = primitive.bounds();
        let mut best = cap;
        // (gap to the node's box, as ordered bits, node): gaps are ≥ 0, so their bits
        // order as the numbers do.
        let mut open = BinaryHeap::new();
        open.push(Reverse((
            self.nodes[0].bounds.gap(&bounds).to_bits(),
            0usize,
        )));
        while let Some(Reverse((gap_bits, n))) = open.pop() {
            if f64::from_bits(gap_bits) >= best {
                break;
            }
            let node = self.nodes[n];
            if node.count == 0 {
                for child in [n + 1, node.right as usize] {
                    let gap = self.nodes[child].bounds.gap(&bounds);
                    if gap < best {
                        open.push(Reverse((gap.to_bits(), child)));
                    }
                }
                continue;
            }
            let range = node.first as usize..(node.first + node.count) as usize;
            for t in &self.triangles[range] {
                let corners = self.corners(t);
                if Aabb::of(&corners).gap(&bounds) < best {
                    best = best.min(primitive.gap_to(&corners, best));
                }
            }
            if best <= 0.0 {
                return 0.0;
            }
        }
        if self.wholly_inside_one_another(primitive, &bounds) {
            return 0.0;
        }
        best
    }

    /// Distance along `dir` (unit) from `origin` to the surface within `max`, the part
    /// taken as hollow (a ray starting inside finds the surface too).
    pub fn cast_ray(&self, origin: &Point3<f64>, dir: &Vector3<f64>, max: f64) -> Option<f64> {
        let nearest = std::cell::Cell::new(None::<f64>);
        self.walk(
            &mut |b| {
                b.ray_span(origin, dir, nearest.get().unwrap_or(max))
                    .is_some()
            },
            &mut |t| {
                if let Some(s) = ray_triangle(origin, dir, t)
                    && s >= 0.0
                    && s <= nearest.get().unwrap_or(max)
                {
                    nearest.set(Some(s));
                }
                false
            },
        );
        nearest.get()
    }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod equivalence;
