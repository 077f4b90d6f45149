//! Independent time-optimal references for the tests and the optimality bench, sharing
//! nothing with the reachability pass but the path: their grids are their own and their
//! constraints are checked where they are, not rewritten as lines.
//!
//! [`integrated_time`], the reference the timing is measured against: the phase plane
//! (s, ṡ) integrated in fine steps, backwards at the hardest deceleration and forwards at
//! the hardest acceleration. [`least_time`], a cross-check of another kind: dynamic
//! programming over the phase plane as Shin and McKay posed it, stations along the path
//! and speed levels at each from rest up to the fastest the joints allow there, a step
//! between levels of neighbouring stations at the constant s̈ that joins them allowed when
//! every joint keeps its limits at both ends, every pair of levels a step can join tried.

use super::spline::{JointSpline, PathPoint};
use super::timing::{TimingLimits, runs};
use crate::kinematics::Joints;

/// Steps of the integration along a run.
pub const STEPS: usize = 20_000;

/// The least time (s) along the joint path `path` from rest to rest with `limits`' speed
/// and acceleration (not its jerk), run by run between the corners the timing stops at,
/// each along the spline the timing uses, by [`integrated_time`]: what
/// [`super::timing::time_path`] is measured against.
pub fn path_time(path: &[Joints], limits: &TimingLimits) -> f64 {
    runs(path, &limits.speed_rad_s)
        .into_iter()
        .map(|run| {
            let spline = JointSpline::through(run, &limits.speed_rad_s);
            if spline.length() <= 1e-12 {
                return 0.0;
            }
            integrated_time(&spline, &limits.speed_rad_s, &limits.accel_rad_s2, STEPS)
        })
        .sum()
}

/// The least time (s) along `spline` from rest to rest by integrating the phase plane in
/// `steps` small steps of s: backwards from rest at the end at the hardest deceleration
/// the joints allow (each step's start found by bisection, never above the fastest the
/// joints can hold there), then forwards from rest at the hardest acceleration, never
/// above the backward curve. Over steps this fine it converges to the time-optimal profile
/// of the path itself, whatever grid a timing chose.
pub fn integrated_time(spline: &JointSpline, speed: &Joints, accel: &Joints, steps: usize) -> f64 {
    let length = spline.length();
    let h = length / steps as f64;
    let points: Vec<PathPoint> = (0..=steps)
        .map(|k| spline.at(if k == steps { length } else { h * k as f64 }))
        .collect();
    let mut backward = vec![0.0; steps + 1];
    for k in (0..steps).rev() {
        let p = &points[k];
        let reaches = |x: f64| {
            let (low, high) = acceleration_range(p, x, accel);
            low <= high && x + 2.0 * h * low <= backward[k + 1]
        };
        let (mut lo, mut hi) = (0.0, fastest(p, speed, accel));
        if reaches(hi) {
            lo = hi;
        } else {
            for _ in 0..50 {
                let mid = 0.5 * (lo + hi);
                if reaches(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
        }
        backward[k] = lo;
    }
    backward[0] = 0.0;
    let (mut x, mut time) = (0.0_f64, 0.0);
    for k in 0..steps {
        let (_, high) = acceleration_range(&points[k], x, accel);
        let next = (x + 2.0 * h * high).clamp(0.0, backward[k + 1]);
        let speed_sum = x.sqrt() + next.sqrt();
        if speed_sum <= 0.0 {
            return f64::INFINITY;
        }
        time += 2.0 * h / speed_sum;
        x = next;
    }
    time
}

/// Within the joints' limits at `p` moving at ṡ² = `x` with s̈ = `u`.
fn allowed(p: &PathPoint, x: f64, u: f64, speed: &Joints, accel: &Joints) -> bool {
    (0..6).all(|i| {
        (p.d1[i] * x.sqrt()).abs() <= speed[i] * (1.0 + 1e-12)
            && (p.d1[i] * u + p.d2[i] * x).abs() <= accel[i] * (1.0 + 1e-12)
    })
}

/// Whether some s̈ keeps every joint within its acceleration limit at `p` at ṡ² = `x`,
/// and every joint within its speed limit.
fn holdable(p: &PathPoint, x: f64, speed: &Joints, accel: &Joints) -> bool {
    let (low, high) = acceleration_range(p, x, accel);
    low <= high && (0..6).all(|i| (p.d1[i] * x.sqrt()).abs() <= speed[i])
}

/// The largest ṡ² the joints can hold at `p` (the set of them is an interval from 0: the
/// limits are linear in ṡ² and s̈, and at rest s̈ = 0 keeps them), found by bisection.
fn fastest(p: &PathPoint, speed: &Joints, accel: &Joints) -> f64 {
    let mut high = 1.0;
    while holdable(p, high, speed, accel) && high < 1e6 {
        high *= 2.0;
    }
    let mut low = 0.0;
    for _ in 0..60 {
        let mid = 0.5 * (low + high);
        if holdable(p, mid, speed, accel) {
            low = mid;
        } else {
            high = mid;
        }
    }
    low
}

/// The least time (s) along `spline` from rest to rest, over `stations` even intervals
/// with `levels` + 1 speed levels at each and `controls` + 1 accelerations tried from
/// each level besides the levels they reach.
pub fn least_time(
    spline: &JointSpline,
    speed: &Joints,
    accel: &Joints,
    stations: usize,
    levels: usize,
    controls: usize,
) -> f64 {
    let length = spline.length();
    let at = |k: usize| match k == stations {
        true => length,
        false => length * k as f64 / stations as f64,
    };
    let points: Vec<PathPoint> = (0..=stations).map(|k| spline.at(at(k))).collect();
    // Each station's levels of ṡ² (ṡ even from 0 to the fastest; the ends at rest).
    let grid: Vec<Vec<f64>> = points
        .iter()
        .enumerate()
        .map(|(k, p)| {
            if k == 0 || k == stations {
                return vec![0.0];
            }
            let top = fastest(p, speed, accel).sqrt();
            (0..=levels)
                .map(|j| (top * j as f64 / levels as f64).powi(2))
                .collect()
        })
        .collect();
    // Backwards from rest at the end: the least time to go on from each level.
    let mut after: Vec<f64> = vec![0.0];
    for k in (0..stations).rev() {
        let delta = at(k + 1) - at(k);
        let next = &grid[k + 1];
        let top = next[next.len() - 1];
        let here: Vec<f64> = grid[k]
            .iter()
            .map(|&xa| {
                // What s̈ allowed here reaches at the next station (u = Δx / 2Δs): its
                // levels in that range (every one, or as many as there are controls), and
                // evenly spread values between them, the time to go on from there
                // interpolated between the two levels around it.
                let (low, high) = acceleration_range(&points[k], xa, accel);
                if low > high {
                    return f64::INFINITY;
                }
                let (from, to) = (
                    (xa + 2.0 * delta * low).max(0.0),
                    (xa + 2.0 * delta * high).min(top),
                );
                if from > to {
                    return f64::INFINITY;
                }
                let (first, last) = (
                    next.partition_point(|&x| x < from),
                    next.partition_point(|&x| x <= to),
                );
                let stride = (last.saturating_sub(first) / controls).max(1);
                let exact = (first..last).step_by(stride).map(|b| next[b]);
                let spread =
                    (0..=controls).map(|c| from + (to - from) * c as f64 / controls as f64);
                exact
                    .chain(spread)
                    .filter_map(|xb| {
                        let u = (xb - xa) / (2.0 * delta);
                        (xa + xb > 0.0
                            && allowed(&points[k], xa, u, speed, accel)
                            && allowed(&points[k + 1], xb, u, speed, accel))
                        .then(|| 2.0 * delta / (xa.sqrt() + xb.sqrt()) + between(next, &after, xb))
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        after = here;
    }
    after[0]
}

/// `values` (one per level of `levels`, ṡ² rising) at ṡ² = `x`: exact at a level, else
/// linear between the two levels around it (unknown next to a level with none).
fn between(levels: &[f64], values: &[f64], x: f64) -> f64 {
    let above = levels.partition_point(|&l| l < x);
    if above < levels.len() && levels[above] == x {
        return values[above];
    }
    if above == 0 || above == levels.len() {
        return f64::INFINITY;
    }
    let (x0, x1) = (levels[above - 1], levels[above]);
    let w = (x - x0) / (x1 - x0);
    (1.0 - w) * values[above - 1] + w * values[above]
}

/// The s̈ every joint's acceleration limit allows at `p` moving at ṡ² = `x`, as an
/// interval (empty when low > high).
fn acceleration_range(p: &PathPoint, x: f64, accel: &Joints) -> (f64, f64) {
    let (mut low, mut high) = (f64::NEG_INFINITY, f64::INFINITY);
    for (i, a) in accel.iter().enumerate() {
        let (from, to) = (-a - p.d2[i] * x, a - p.d2[i] * x);
        if p.d1[i].abs() > 1e-12 {
            let (u0, u1) = (from / p.d1[i], to / p.d1[i]);
            low = low.max(u0.min(u1));
            high = high.min(u0.max(u1));
        } else if from > 0.0 || to < 0.0 {
            return (1.0, 0.0);
        }
    }
    (low, high)
}

/// The tests' curved path: `intervals` + 1 knots around an arc in J1/J2 with J4 drifting.
pub fn arc(intervals: usize) -> Vec<Joints> {
    (0..=intervals)
        .map(|k| {
            let u = k as f64 / intervals as f64;
            [
                0.4 * (2.0 * u).sin(),
                0.3 * (1.0 - (2.0 * u).cos()),
                0.0,
                0.2 * u,
                0.0,
                0.0,
            ]
        })
        .collect()
}
