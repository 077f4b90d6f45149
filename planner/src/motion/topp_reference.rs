//! An independent time-optimal reference for the tests: dynamic programming over the phase
//! plane (s, ṡ) of a path, as Shin and McKay posed it. Stations along the path and speed
//! levels ṡ at each; a step from one station to the next at constant s̈ is allowed when
//! every joint keeps its speed and acceleration limits at both ends of the step, and the
//! least total time from rest to rest is found by going backwards over the stations. It
//! shares nothing with the reachability pass but the path: its grid is its own, its
//! constraints are checked where they are, not rewritten as lines, and it searches every
//! speed level instead of taking the greatest.

use super::spline::{JointSpline, PathPoint};
use crate::kinematics::Joints;

/// The s̈ every joint's acceleration limit allows at `p` moving at ṡ² = `x`, as an
/// interval (empty when low > high).
fn accelerations(p: &PathPoint, x: f64, accel: &Joints) -> (f64, f64) {
    let (mut low, mut high) = (f64::NEG_INFINITY, f64::INFINITY);
    for (i, a) in accel.iter().enumerate() {
        // −a ≤ d1·u + d2·x ≤ a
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

/// Within the joints' limits at `p` moving at ṡ² = `x` with s̈ = `u`.
fn allowed(p: &PathPoint, x: f64, u: f64, speed: &Joints, accel: &Joints) -> bool {
    (0..6).all(|i| {
        (p.d1[i] * x.sqrt()).abs() <= speed[i] * (1.0 + 1e-12)
            && (p.d1[i] * u + p.d2[i] * x).abs() <= accel[i] * (1.0 + 1e-12)
    })
}

/// The least time (s) along `spline` from rest to rest, over `stations` intervals,
/// `levels` levels of ṡ² and `controls` values of s̈ tried from each. The levels first
/// span all the speed limits allow, then, searched again, a quarter more than the fastest
/// the first search went, so they are fine where the path is travelled.
pub fn least_time(
    spline: &JointSpline,
    speed: &Joints,
    accel: &Joints,
    stations: usize,
    levels: usize,
    controls: usize,
) -> f64 {
    let length = spline.length();
    let points: Vec<PathPoint> = (0..=stations)
        .map(|k| spline.at(length * k as f64 / stations as f64))
        .collect();
    let top = points
        .iter()
        .map(|p| {
            (0..6)
                .filter(|&i| p.d1[i].abs() > 1e-12)
                .map(|i| (speed[i] / p.d1[i]).powi(2))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
        .min(1e3);
    let search = Search {
        points: &points,
        delta: length / stations as f64,
        speed,
        accel,
        levels,
        controls,
    };
    let (_, peak) = search.run(top);
    search.run((1.25 * peak).min(top)).0
}

struct Search<'a> {
    points: &'a [PathPoint],
    delta: f64,
    speed: &'a Joints,
    accel: &'a Joints,
    levels: usize,
    controls: usize,
}

impl Search<'_> {
    /// The least time with levels of ṡ² up to `top`, and the largest ṡ² on its way.
    fn run(&self, top: f64) -> (f64, f64) {
        let (levels, delta) = (self.levels, self.delta);
        let stations = self.points.len() - 1;
        let step = top / levels as f64;
        // Backwards from rest at the end: the least time to go on from each level, and
        // the ṡ² at the next station it goes on to.
        let mut after = vec![f64::INFINITY; levels + 1];
        after[0] = 0.0;
        let mut choices = vec![vec![0.0; levels + 1]; stations];
        for k in (0..stations).rev() {
            let mut here = vec![f64::INFINITY; levels + 1];
            for a in 0..=levels {
                if k == 0 && a != 0 {
                    break;
                }
                let xa = step * a as f64;
                let (low, high) = accelerations(&self.points[k], xa, self.accel);
                if low > high
                    || !allowed(
                        &self.points[k],
                        xa,
                        0.5 * (low + high),
                        self.speed,
                        self.accel,
                    )
                {
                    continue;
                }
                // Levels the station's accelerations reach exactly (every one, or as many
                // as there are controls), and evenly spread accelerations landing between
                // levels (the time to go on from there interpolated, unknown next to a
                // level with none).
                let (from, to) = (xa + 2.0 * delta * low, xa + 2.0 * delta * high);
                let (first, last) = (
                    (from / step).ceil().max(0.0) as usize,
                    (to / step).floor().min(levels as f64) as usize,
                );
                let stride = (last.saturating_sub(first) / self.controls).max(1);
                let exact = (first..=last).step_by(stride);
                let spread = (0..=self.controls)
                    .map(|c| from + (to - from) * c as f64 / self.controls as f64);
                for xb in exact.map(|b| step * b as f64).chain(spread) {
                    if !(0.0..=top).contains(&xb) || xa + xb <= 0.0 {
                        continue;
                    }
                    let u = (xb - xa) / (2.0 * delta);
                    if !allowed(&self.points[k + 1], xb, u, self.speed, self.accel) {
                        continue;
                    }
                    let time =
                        2.0 * delta / (xa.sqrt() + xb.sqrt()) + interpolate(&after, xb / step);
                    if time < here[a] {
                        here[a] = time;
                        choices[k][a] = xb;
                    }
                }
            }
            after = here;
        }
        // The way it found, from rest, to the nearest level at each station.
        let (mut x, mut peak) = (0.0_f64, 0.0_f64);
        for choice in &choices {
            x = choice[((x / step).round() as usize).min(levels)];
            peak = peak.max(x);
        }
        (after[0], peak)
    }
}

/// `values` at the fractional index `at`: linear between its neighbours, exact at one.
fn interpolate(values: &[f64], at: f64) -> f64 {
    let below = at.floor() as usize;
    let w = at - below as f64;
    if w < 1e-9 {
        return values[below];
    }
    if below + 1 >= values.len() {
        return f64::INFINITY;
    }
    (1.0 - w) * values[below] + w * values[below + 1]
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
