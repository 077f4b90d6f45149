//! Blended corners: a joint polyline's inner corners cut by quartic Bézier arcs, so the
//! timing takes the polyline as one run the arm travels without stopping.
//!
//! The arc at corner C between legs of unit directions u₁, u₂ has the control points
//! C − 2a·u₁, C − a·u₁, C, C + a·u₂, C + 2a·u₂: three on each leg, so it leaves the leg
//! with the leg's direction and no curvature (the acceleration along the path does not
//! jump where the arc begins), and it comes nearest C halfway, at C − 3a·(u₁ − u₂)/8:
//! a = 8·tol / (3·maxᵢ |u₁ᵢ − u₂ᵢ|) keeps every joint within `tol` of the corner. The arc is
//! sampled finely enough that no knot
//! turns by more than the timing's corner fraction, and the legs next to it start at the
//! arc's spacing and widen from there, so the spline through the knots cannot swing wide
//! of the polyline where the curvature begins.

use crate::kinematics::Joints;

/// Largest change of the direction (unit vector in joint space) from one arc knot to the
/// next: well under the timing's corner fraction for any speed ratio of the joints.
const ARC_TURN: f64 = 0.002;

/// How much wider each knot interval of a leg is than the one before it, from an arc out.
const LEG_GROWTH: f64 = 1.5;

/// Largest fraction of a leg one arc may take.
const MAX_LEG_SHARE: f64 = 0.45;

/// `path` with the inner knots `round[k]` replaced by arcs within `tolerance_rad` of
/// them (every joint); the other knots kept as they are.
pub fn rounded(path: &[Joints], round: &[bool], tolerance_rad: f64) -> Vec<Joints> {
    let n = path.len();
    // Each corner's arc: entry, control point, exit, number of knots.
    let arcs: Vec<Option<Arc>> = (0..n)
        .map(|k| {
            let inner = k > 0 && k + 1 < n;
            inner
                .then(|| round.get(k).copied().unwrap_or(false))
                .filter(|r| *r)
                .and_then(|_| Arc::at(&path[k - 1], &path[k], &path[k + 1], tolerance_rad))
        })
        .collect();
    let mut out = vec![path[0]];
    for k in 1..n {
        // The leg from the previous corner's exit (or knot) to this corner's entry.
        let (start, start_h) = match &arcs[k - 1] {
            Some(arc) => (arc.exit(), Some(arc.spacing())),
            None => (path[k - 1], None),
        };
        let (end, end_h) = match &arcs[k] {
            Some(arc) => (arc.entry(), Some(arc.spacing())),
            None => (path[k], None),
        };
        out.extend(leg(&start, &end, start_h, end_h));
        if let Some(arc) = &arcs[k] {
            out.extend(arc.knots());
        }
    }
    out
}

struct Arc {
    /// The five control points.
    control: [Joints; 5],
    /// How far along each leg from the corner the arc begins (rad).
    cut: f64,
    knots: usize,
}

impl Arc {
    /// The arc at corner `c` between `a` and `b`, or `None` where there is no corner.
    fn at(a: &Joints, c: &Joints, b: &Joints, tolerance: f64) -> Option<Self> {
        let (l1, l2) = (distance(a, c), distance(c, b));
        if l1 <= 1e-9 || l2 <= 1e-9 {
            return None;
        }
        let u1: Joints = std::array::from_fn(|i| (c[i] - a[i]) / l1);
        let u2: Joints = std::array::from_fn(|i| (b[i] - c[i]) / l2);
        let turn = (0..6).map(|i| (u1[i] - u2[i]).abs()).fold(0.0, f64::max);
        if turn <= 1e-9 {
            return None;
        }
        let cut = (16.0 * tolerance / (3.0 * turn)).min(MAX_LEG_SHARE * l1.min(l2));
        let a = cut / 2.0;
        let along = |u: &Joints, f: f64| -> Joints { std::array::from_fn(|i| c[i] + f * u[i]) };
        Some(Self {
            control: [
                along(&u1, -2.0 * a),
                along(&u1, -a),
                *c,
                along(&u2, a),
                along(&u2, 2.0 * a),
            ],
            cut,
            knots: ((distance(&u1, &u2) / ARC_TURN).ceil() as usize).max(2),
        })
    }

    fn entry(&self) -> Joints {
        self.control[0]
    }

    fn exit(&self) -> Joints {
        self.control[4]
    }

    /// The arc's knot spacing near its ends (rad): it leaves the leg at 4a per unit of
    /// its parameter.
    fn spacing(&self) -> f64 {
        2.0 * self.cut / self.knots as f64
    }

    /// The arc's knots after its entry, its exit last.
    fn knots(&self) -> impl Iterator<Item = Joints> + '_ {
        (1..=self.knots).map(|j| {
            let t = j as f64 / self.knots as f64;
            let s = 1.0 - t;
            let w = [
                s.powi(4),
                4.0 * s.powi(3) * t,
                6.0 * s * s * t * t,
                4.0 * s * t.powi(3),
                t.powi(4),
            ];
            std::array::from_fn(|i| (0..5).map(|k| w[k] * self.control[k][i]).sum())
        })
    }
}

/// The knots of the straight leg a → b after a, b last: spaced `start_h` / `end_h` next to
/// an arc at that end and widening away from it, none in between where neither end has one.
fn leg(a: &Joints, b: &Joints, start_h: Option<f64>, end_h: Option<f64>) -> Vec<Joints> {
    let length = distance(a, b);
    let half = if start_h.is_some() && end_h.is_some() {
        length / 2.0
    } else {
        length
    };
    let widening = |h: f64| {
        let mut at = Vec::new();
        let (mut s, mut step) = (h, h);
        while s < half - 0.5 * step {
            at.push(s);
            step *= LEG_GROWTH;
            s += step;
        }
        at
    };
    let mut at: Vec<f64> = start_h.map(widening).unwrap_or_default();
    if start_h.is_some() && end_h.is_some() {
        at.push(half);
    }
    let mut from_end: Vec<f64> = end_h
        .map(widening)
        .unwrap_or_default()
        .into_iter()
        .map(|s| length - s)
        .collect();
    from_end.reverse();
    at.extend(from_end);
    let point = |s: f64| -> Joints { std::array::from_fn(|i| a[i] + (b[i] - a[i]) * s / length) };
    at.into_iter()
        .filter(|s| *s > 0.0 && *s < length)
        .map(point)
        .chain(std::iter::once(*b))
        .collect()
}

fn distance(a: &Joints, b: &Joints) -> f64 {
    (0..6).map(|i| (b[i] - a[i]).powi(2)).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::spline::JointSpline;
    use crate::motion::timing::runs;

    // The IRB140's speed limits (200, 200, 260, 360, 360, 450 °/s), rounded.
    const SPEED: Joints = [3.49, 3.49, 4.54, 6.3, 6.3, 7.85];

    /// A detour like the planner's: up, across, down, in several joints at once.
    fn detour() -> Vec<Joints> {
        vec![
            [0.0, 0.3, 0.2, 0.0, 1.2, 0.0],
            [0.05, 0.05, -0.1, 0.02, 1.1, 0.3],
            [1.3, 0.1, -0.05, -0.1, 1.15, 1.0],
            [1.35, 0.35, 0.25, -0.1, 1.25, 1.1],
        ]
    }

    /// The largest distance (any joint) from `q` to the polyline `path`.
    fn off_polyline(q: &Joints, path: &[Joints]) -> f64 {
        path.windows(2)
            .map(|w| {
                let d: Joints = std::array::from_fn(|i| w[1][i] - w[0][i]);
                let dd: f64 = d.iter().map(|x| x * x).sum();
                let t = ((0..6).map(|i| (q[i] - w[0][i]) * d[i]).sum::<f64>() / dd).clamp(0.0, 1.0);
                (0..6)
                    .map(|i| (q[i] - w[0][i] - t * d[i]).abs())
                    .fold(0.0, f64::max)
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn a_blended_detour_is_one_run_within_its_tolerance() {
        let path = detour();
        assert_eq!(
            runs(&path, &SPEED).len(),
            3,
            "the detour stops at both corners"
        );
        let tolerance = 0.05;
        let blended = rounded(&path, &[false, true, true, false], tolerance);
        assert_eq!(
            runs(&blended, &SPEED).len(),
            1,
            "the blended detour does not stop"
        );
        assert_eq!(blended.first(), path.first());
        assert_eq!(blended.last(), path.last());
        // Every knot within the tolerance of the corner it cuts, and the spline through
        // them (what the arm follows) within it too, and within a hair of the knots' polyline.
        let spline = JointSpline::through(&blended, &SPEED);
        let mut nearest = [f64::INFINITY; 2];
        for k in 0..=20_000 {
            let q = spline.at(spline.length() * k as f64 / 20_000.0).q;
            let off = off_polyline(&q, &path);
            assert!(off <= tolerance * (1.0 + 1e-6), "{off} rad off the detour");
            assert!(
                off_polyline(&q, &blended) < 1e-4,
                "the spline swings off its knots"
            );
            for (n, corner) in nearest.iter_mut().zip(&path[1..3]) {
                let d = (0..6).map(|i| (q[i] - corner[i]).abs()).fold(0.0, f64::max);
                *n = n.min(d);
            }
        }
        // Each corner cut: the arm passes it no nearer than half the tolerance (in the
        // joint that turns most, the tolerance itself halfway round the arc).
        for n in nearest {
            assert!(
                (0.5 * tolerance..=tolerance * (1.0 + 1e-3)).contains(&n),
                "{n} rad from its corner"
            );
        }
    }

    #[test]
    fn a_corner_not_asked_for_is_kept() {
        let path = detour();
        let blended = rounded(&path, &[false, false, true, false], 0.05);
        assert!(blended.contains(&path[1]));
        assert!(!blended.contains(&path[2]));
        assert_eq!(runs(&blended, &SPEED).len(), 2);
        assert_eq!(rounded(&path, &[false; 4], 0.05), path);
    }
}
