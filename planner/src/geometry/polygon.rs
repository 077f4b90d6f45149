//! 2D helpers on points of a plane (f64).

use nalgebra::{Point2, Vector2};

/// z of the 2D cross product (b − a) × (c − a): positive when a, b, c turn left.
pub fn cross(a: &Point2<f64>, b: &Point2<f64>, c: &Point2<f64>) -> f64 {
    let (u, v) = (b - a, c - a);
    u.x * v.y - u.y * v.x
}

/// Indices of the convex hull of `points`, counter-clockwise, collinear points dropped
/// (Andrew's monotone chain).
pub fn convex_hull(points: &[Point2<f64>], tolerance: f64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| {
        points[a]
            .x
            .total_cmp(&points[b].x)
            .then(points[a].y.total_cmp(&points[b].y))
    });
    order.dedup_by(|a, b| (points[*a] - points[*b]).norm() <= tolerance);
    if order.len() < 3 {
        return order;
    }
    let mut hull: Vec<usize> = Vec::with_capacity(order.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let sequence: Box<dyn Iterator<Item = &usize>> = if pass == 0 {
            Box::new(order.iter())
        } else {
            Box::new(order.iter().rev())
        };
        for &i in sequence {
            while hull.len() >= start + 2 && {
                let (a, b) = (points[hull[hull.len() - 2]], points[hull[hull.len() - 1]]);
                // The cross product is |ab| times the distance of the point from the
                // line ab: within `tolerance` of it is no turn.
                cross(&a, &b, &points[i]) <= tolerance * (b - a).norm()
            } {
                hull.pop();
            }
            hull.push(i);
        }
        hull.pop();
    }
    hull
}

/// The area a simple polygon encloses (its points in order, either way round).
pub fn area(points: &[Point2<f64>]) -> f64 {
    let n = points.len();
    let twice: f64 = (0..n)
        .map(|k| {
            let (a, b) = (points[k], points[(k + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum();
    twice.abs() / 2.0
}

/// Distance from `p` to segment a–b.
pub fn distance_to_segment(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let ab: Vector2<f64> = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// Signed distance from `p` to the border of a counter-clockwise convex polygon:
/// positive inside, negative outside.
pub fn signed_distance_to_convex_border(polygon: &[Point2<f64>], p: &Point2<f64>) -> f64 {
    let n = polygon.len();
    let mut inside = true;
    let mut nearest = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (&polygon[i], &polygon[(i + 1) % n]);
        nearest = nearest.min(distance_to_segment(p, a, b));
        if cross(a, b, p) < 0.0 {
            inside = false;
        }
    }
    if inside { nearest } else { -nearest }
}

/// Barycentric coordinates of `p` in triangle a, b, c.
pub fn barycentric(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>, c: &Point2<f64>) -> [f64; 3] {
    let area = cross(a, b, c);
    [
        cross(p, b, c) / area,
        cross(a, p, c) / area,
        cross(a, b, p) / area,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_inner_and_edge_points() {
        let pts = [
            (0.0, 0.0),
            (1.0, 0.0),
            (0.5, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
            (0.5, 0.5),
        ]
        .map(|(x, y)| Point2::new(x, y));
        let hull = convex_hull(&pts, 1e-12);
        assert_eq!(hull, vec![0, 1, 3, 4]);
    }

    #[test]
    fn border_distance_is_signed() {
        let square =
            [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)].map(|(x, y)| Point2::new(x, y));
        assert!(
            (signed_distance_to_convex_border(&square, &Point2::new(0.5, 0.2)) - 0.2).abs() < 1e-15
        );
        assert!(
            (signed_distance_to_convex_border(&square, &Point2::new(1.5, 0.5)) + 0.5).abs() < 1e-15
        );
    }
}
