//! The geometric path a run of knots is timed along: the natural cubic spline through them,
//! one per joint, over a common parameter s (the chord length of the joints scaled by their
//! speed limits, so a unit of s is about a second of the fastest joint move). It passes
//! through every knot, so on a straight joint move it is the line itself, and on the dense
//! knots of a straight flange line (one per collision step) it stays within a hair of the
//! checked polyline while giving the path a curvature d²q/ds² the timing can respect.

use crate::kinematics::Joints;

/// A C² joint path through knots.
#[derive(Debug, Clone)]
pub struct JointSpline {
    /// The knots' parameters, increasing from 0.
    s: Vec<f64>,
    q: Vec<Joints>,
    /// d²q/ds² at each knot (zero at both ends: a natural spline).
    m: Vec<Joints>,
}

/// Position, first and second derivative with respect to s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    pub q: Joints,
    pub d1: Joints,
    pub d2: Joints,
}

impl JointSpline {
    /// The spline through `knots` (repeated knots dropped), parameterised by their chord
    /// length with each joint's travel divided by `scale` (its speed limit).
    pub fn through(knots: &[Joints], scale: &Joints) -> Self {
        let mut s = vec![0.0];
        let mut q = vec![knots[0]];
        for k in &knots[1..] {
            let last = q[q.len() - 1];
            let chord = (0..6)
                .map(|i| ((k[i] - last[i]) / scale[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            if chord > 1e-12 {
                s.push(s[s.len() - 1] + chord);
                q.push(*k);
            }
        }
        // A last knot dropped for repeating the one before still ends the path exactly.
        let n = q.len();
        q[n - 1] = knots[knots.len() - 1];
        let m = second_derivatives(&s, &q);
        Self { s, q, m }
    }

    /// The parameter at the last knot.
    pub fn length(&self) -> f64 {
        self.s[self.s.len() - 1]
    }

    /// The knots' parameters.
    pub fn knots(&self) -> &[f64] {
        &self.s
    }

    /// The path at `s` (clamped to the path).
    pub fn at(&self, s: f64) -> PathPoint {
        let n = self.s.len();
        if n == 1 {
            return PathPoint {
                q: self.q[0],
                d1: [0.0; 6],
                d2: [0.0; 6],
            };
        }
        let s = s.clamp(0.0, self.length());
        // The interval [s_k, s_k+1] holding s.
        let k = self.s.partition_point(|&x| x <= s).clamp(1, n - 1) - 1;
        let (h, a, b) = (self.s[k + 1] - self.s[k], self.s[k + 1] - s, s - self.s[k]);
        let (q0, q1, m0, m1) = (&self.q[k], &self.q[k + 1], &self.m[k], &self.m[k + 1]);
        let mut p = PathPoint {
            q: [0.0; 6],
            d1: [0.0; 6],
            d2: [0.0; 6],
        };
        for i in 0..6 {
            let (c0, c1) = (q0[i] / h - m0[i] * h / 6.0, q1[i] / h - m1[i] * h / 6.0);
            p.q[i] = (m0[i] * a * a * a + m1[i] * b * b * b) / (6.0 * h) + c0 * a + c1 * b;
            p.d1[i] = (m1[i] * b * b - m0[i] * a * a) / (2.0 * h) + c1 - c0;
            p.d2[i] = (m0[i] * a + m1[i] * b) / h;
        }
        // Exactly the knots at the knots (the formula rounds).
        if b == 0.0 {
            p.q = *q0;
        } else if a == 0.0 {
            p.q = *q1;
        }
        p
    }
}

/// The natural spline's second derivatives at the knots: the tridiagonal system solved by
/// elimination (every joint shares the matrix).
fn second_derivatives(s: &[f64], q: &[Joints]) -> Vec<Joints> {
    let n = s.len();
    let mut m = vec![[0.0; 6]; n];
    if n < 3 {
        return m;
    }
    let h: Vec<f64> = s.windows(2).map(|w| w[1] - w[0]).collect();
    // Rows 1..n-1: h[k-1]·m[k-1] + 2(h[k-1]+h[k])·m[k] + h[k]·m[k+1] = rhs[k].
    let mut diag = vec![0.0; n];
    let mut rhs = vec![[0.0; 6]; n];
    for k in 1..n - 1 {
        diag[k] = 2.0 * (h[k - 1] + h[k]);
        for i in 0..6 {
            rhs[k][i] = 6.0 * ((q[k + 1][i] - q[k][i]) / h[k] - (q[k][i] - q[k - 1][i]) / h[k - 1]);
        }
    }
    for k in 2..n - 1 {
        let w = h[k - 1] / diag[k - 1];
        diag[k] -= w * h[k - 1];
        let previous = rhs[k - 1];
        for i in 0..6 {
            rhs[k][i] -= w * previous[i];
        }
    }
    for k in (1..n - 1).rev() {
        for i in 0..6 {
            let next = if k + 1 < n - 1 { m[k + 1][i] } else { 0.0 };
            m[k][i] = (rhs[k][i] - h[k] * next) / diag[k];
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCALE: Joints = [1.0; 6];

    #[test]
    fn two_knots_are_the_straight_line() {
        let spline = JointSpline::through(&[[0.0; 6], [0.3, -0.4, 0.0, 0.0, 0.0, 0.0]], &SCALE);
        assert!((spline.length() - 0.5).abs() < 1e-12);
        let p = spline.at(0.25);
        assert!((p.q[0] - 0.15).abs() < 1e-12 && (p.q[1] + 0.2).abs() < 1e-12);
        assert!((p.d1[0] - 0.6).abs() < 1e-12 && p.d2.iter().all(|v| *v == 0.0));
    }

    #[test]
    fn a_repeated_last_knot_still_ends_the_path_exactly() {
        let end = [0.3, 0.2, 0.1, 0.0, 0.0, 0.0];
        let nearly = end.map(|v| v - 1e-14);
        let spline = JointSpline::through(&[[0.0; 6], nearly, end], &SCALE);
        assert_eq!(spline.knots().len(), 2);
        assert_eq!(spline.at(spline.length()).q, end);
    }

    #[test]
    fn it_passes_through_its_knots_and_follows_a_smooth_curve() {
        // Knots on a circle of radius 1 in J1/J2: the spline is close to the circle between
        // them and its curvature is close to the circle's.
        let knots: Vec<Joints> = (0..=40)
            .map(|k| {
                let u = k as f64 / 40.0 * 1.5;
                [u.cos(), u.sin(), 0.0, 0.0, 0.0, 0.0]
            })
            .collect();
        let spline = JointSpline::through(&knots, &SCALE);
        for (k, s) in spline.knots().iter().enumerate() {
            assert_eq!(spline.at(*s).q, knots[k]);
        }
        let s = spline.knots()[20] + 0.5 * (spline.knots()[21] - spline.knots()[20]);
        let p = spline.at(s);
        assert!(((p.q[0].powi(2) + p.q[1].powi(2)).sqrt() - 1.0).abs() < 1e-5);
        let speed = (p.d1[0].powi(2) + p.d1[1].powi(2)).sqrt();
        let curvature = (p.d2[0].powi(2) + p.d2[1].powi(2)).sqrt();
        assert!((speed - 1.0).abs() < 1e-3, "{speed}");
        assert!((curvature - 1.0).abs() < 1e-2, "{curvature}");
    }
}
