//! Exact f64 geometry of one triangle against one primitive: where a ray crosses it, and
//! lower bounds of its distance to a box, a cylinder or a ball (0 when they meet).

use nalgebra::{Isometry3, Point2, Point3, Vector3};

/// Where the line `origin + s·dir` crosses triangle `t` (Möller–Trumbore), if it does.
pub(super) fn ray_triangle(
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
    t: &[Point3<f64>; 3],
) -> Option<f64> {
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let p = dir.cross(&e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - t[0];
    let u = s.dot(&p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(&e1);
    let v = dir.dot(&q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(&q) * inv)
}

/// The gap between the projections of a box and a triangle on `axis` (0 when they
/// overlap); any axis's gap is a lower bound of the distance.
fn projected_gap(
    axis: &Vector3<f64>,
    center: &Point3<f64>,
    axes: &[Vector3<f64>; 3],
    half: &Vector3<f64>,
    t: &[Point3<f64>; 3],
) -> f64 {
    // In units of |axis| first: most axes overlap, and those need no square root.
    let c = axis.dot(&center.coords);
    let r: f64 = (0..3).map(|i| half[i] * axis.dot(&axes[i]).abs()).sum();
    let ps = t.map(|p| axis.dot(&p.coords));
    let (lo, hi) = (ps[0].min(ps[1]).min(ps[2]), ps[0].max(ps[1]).max(ps[2]));
    let gap = (lo - (c + r)).max((c - r) - hi);
    if gap <= 0.0 {
        return 0.0;
    }
    let norm = axis.norm();
    // A degenerate axis (parallel edges) separates nothing.
    if norm < 1e-12 { 0.0 } else { gap / norm }
}

/// Separating-axis test of a box and a triangle: the largest gap over the 13 axes (the
/// box's faces, the triangle's plane, and their edges crossed), 0 when none separates.
pub(super) fn box_triangle_gap(
    pose: &Isometry3<f64>,
    half: &Vector3<f64>,
    t: &[Point3<f64>; 3],
    enough: f64,
) -> f64 {
    let center = Point3::from(pose.translation.vector);
    let axes = [Vector3::x(), Vector3::y(), Vector3::z()].map(|v| pose.rotation * v);
    let edges = [t[1] - t[0], t[2] - t[1], t[0] - t[2]];
    let normal = edges[0].cross(&edges[1]);
    // The planes first (they separate most pairs), then the edge pairs.
    let mut gap = projected_gap(&normal, &center, &axes, half, t);
    for axis in &axes {
        if gap >= enough {
            return gap;
        }
        gap = gap.max(projected_gap(axis, &center, &axes, half, t));
    }
    for axis in &axes {
        for e in &edges {
            if gap >= enough {
                return gap;
            }
            gap = gap.max(projected_gap(&axis.cross(e), &center, &axes, half, t));
        }
    }
    gap
}

/// A cylinder and a triangle: the triangle clipped to the cylinder's slab (between its
/// end planes), seen along the axis, against the disk of the cylinder's section. The gap
/// is the larger of the triangle's distance from the slab and its section's from the disk.
pub(super) fn cylinder_triangle_gap(
    pose: &Isometry3<f64>,
    half_length: f64,
    radius: f64,
    t: &[Point3<f64>; 3],
) -> f64 {
    let local = t.map(|p| pose.inverse_transform_point(&p));
    let heights = local.map(|p| p.y);
    let lo = heights[0].min(heights[1]).min(heights[2]);
    let hi = heights[0].max(heights[1]).max(heights[2]);
    let slab_gap = (lo - half_length).max(-half_length - hi).max(0.0);
    if slab_gap > 0.0 {
        return slab_gap;
    }
    // Clip to -h ≤ y ≤ h (Sutherland–Hodgman against the two planes). A triangle cut by
    // two planes keeps at most 5 corners: fixed arrays, no allocation per triangle.
    let mut polygon = [Point3::origin(); 8];
    polygon[..3].copy_from_slice(&local);
    let mut n = 3;
    for sign in [1.0, -1.0] {
        let inside = |p: &Point3<f64>| sign * p.y <= half_length;
        let mut out = [Point3::origin(); 8];
        let mut m = 0;
        for k in 0..n {
            let (a, b) = (polygon[k], polygon[(k + 1) % n]);
            if inside(&a) {
                out[m] = a;
                m += 1;
            }
            if inside(&a) != inside(&b) {
                let s = (half_length - sign * a.y) / (sign * (b.y - a.y));
                out[m] = a + (b - a) * s;
                m += 1;
            }
        }
        (polygon, n) = (out, m);
    }
    let section = |points: &[Point3<f64>]| -> f64 {
        let mut flat = [Point2::origin(); 8];
        for (f, p) in flat.iter_mut().zip(points) {
            *f = Point2::new(p.x, p.z);
        }
        distance_to_polygon(&flat[..points.len()]) - radius
    };
    // Within the slab, the clipped triangle decides exactly whether they meet.
    if n > 0 && section(&polygon[..n]) <= 0.0 {
        return 0.0;
    }
    // Apart: every point of the triangle is at least its radial distance (seen along the
    // axis) from the cylinder, clipped or not.
    section(&local).max(f64::MIN_POSITIVE)
}

/// Distance from the origin to a convex polygon (its points in order; possibly
/// degenerate: a segment or a point).
fn distance_to_polygon(points: &[Point2<f64>]) -> f64 {
    let n = points.len();
    let origin = Point2::origin();
    // Inside when the origin is on one side of every edge.
    let mut sign = 0.0f64;
    let mut inside = n >= 3;
    for k in 0..n {
        let (a, b) = (points[k], points[(k + 1) % n]);
        let cross = (b - a).perp(&(origin - a));
        if cross.abs() > 1e-18 {
            if sign == 0.0 {
                sign = cross.signum();
            } else if cross.signum() != sign {
                inside = false;
            }
        }
    }
    if inside && sign != 0.0 {
        return 0.0;
    }
    (0..n)
        .map(|k| {
            crate::geometry::polygon::distance_to_segment(&origin, &points[k], &points[(k + 1) % n])
        })
        .fold(f64::INFINITY, f64::min)
}

/// The point of triangle `t` closest to `p` (Ericson's region tests).
pub(super) fn closest_on_triangle(p: &Point3<f64>, t: &[Point3<f64>; 3]) -> Point3<f64> {
    let [a, b, c] = *t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}
