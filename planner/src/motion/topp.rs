//! Time-optimal parameterisation of a path within per-joint speed and acceleration limits,
//! by reachability analysis over a grid along the path (the method of TOPP-RA).
//!
//! Along a path q(s), a joint's velocity is q'·ṡ and its acceleration q'·s̈ + q''·ṡ². With
//! x = ṡ² and u = s̈ held constant over each grid interval (so x is linear in s there), every
//! joint's limits are linear in (u, x) at each grid point. A backward pass finds at each
//! point the largest x from which the rest of the path can still be brought to rest; a
//! forward pass from rest then takes the largest u that stays within them. No joint's limit
//! holds back another's: each constraint is its own joint's.

use super::spline::{JointSpline, PathPoint};
use crate::kinematics::Joints;

/// u ≤ or ≥ slope·x + at_zero.
#[derive(Debug, Clone, Copy)]
struct Line {
    slope: f64,
    at_zero: f64,
}

impl Line {
    fn at(&self, x: f64) -> f64 {
        self.slope * x + self.at_zero
    }
}

/// What limits u and x at one grid point: lower and upper lines on u, and a cap on x.
#[derive(Debug, Clone, Copy)]
struct Bounds {
    lower: [Line; 8],
    upper: [Line; 8],
    lows: usize,
    highs: usize,
    x_cap: f64,
}

impl Bounds {
    /// The joints' limits at `p`, slowed by the time scale `scale` (≤ 1): each speed
    /// limit times it, each acceleration limit times its square.
    fn at(p: &PathPoint, speed: &Joints, accel: &Joints, scale: f64) -> Self {
        let flat = Line {
            slope: 0.0,
            at_zero: 0.0,
        };
        let mut b = Self {
            lower: [flat; 8],
            upper: [flat; 8],
            lows: 0,
            highs: 0,
            x_cap: f64::INFINITY,
        };
        for i in 0..6 {
            let (d1, d2, a, v) = (p.d1[i], p.d2[i], accel[i] * scale * scale, speed[i] * scale);
            if d1.abs() > 1e-12 {
                b.x_cap = b.x_cap.min((v / d1).powi(2));
                // -a ≤ d1·u + d2·x ≤ a.
                let (hi, lo) = (
                    Line {
                        slope: -d2 / d1,
                        at_zero: a / d1,
                    },
                    Line {
                        slope: -d2 / d1,
                        at_zero: -a / d1,
                    },
                );
                let (hi, lo) = if d1 > 0.0 { (hi, lo) } else { (lo, hi) };
                b.push_upper(hi);
                b.push_lower(lo);
            } else if d2.abs() > 1e-12 {
                b.x_cap = b.x_cap.min(a / d2.abs());
            }
        }
        b
    }

    fn push_upper(&mut self, line: Line) {
        self.upper[self.highs] = line;
        self.highs += 1;
    }

    fn push_lower(&mut self, line: Line) {
        self.lower[self.lows] = line;
        self.lows += 1;
    }

    /// The same bounds with the next point reachable: 0 ≤ x + 2Δ·u ≤ `next_cap`.
    fn reaching(mut self, delta: f64, next_cap: f64) -> Self {
        let slope = -1.0 / (2.0 * delta);
        self.push_upper(Line {
            slope,
            at_zero: next_cap / (2.0 * delta),
        });
        self.push_lower(Line {
            slope,
            at_zero: 0.0,
        });
        self
    }

    /// The largest x for which some u meets every bound.
    fn largest_x(&self) -> f64 {
        let mut x = self.x_cap;
        for lo in &self.lower[..self.lows] {
            for hi in &self.upper[..self.highs] {
                // lo(x) ≤ hi(x) ⇔ (lo.slope − hi.slope)·x ≤ hi.at_zero − lo.at_zero.
                let (d, c) = (lo.slope - hi.slope, hi.at_zero - lo.at_zero);
                if d > 0.0 {
                    x = x.min(c / d);
                }
            }
        }
        x.max(0.0)
    }

    /// The largest u at `x`.
    fn largest_u(&self, x: f64) -> f64 {
        self.upper[..self.highs]
            .iter()
            .map(|l| l.at(x))
            .fold(f64::INFINITY, f64::min)
    }
}

/// A path timed from rest to rest: the grid along it and ṡ² at each grid point.
#[derive(Debug, Clone)]
pub struct Parameterized {
    pub grid: Vec<f64>,
    pub x: Vec<f64>,
}

impl Parameterized {
    /// The times at the grid points, from 0: over an interval with u constant,
    /// Δt = 2Δs / (ṡₖ + ṡₖ₊₁).
    pub fn times(&self) -> Vec<f64> {
        let mut t = vec![0.0];
        for k in 0..self.grid.len() - 1 {
            let speed = self.x[k].sqrt() + self.x[k + 1].sqrt();
            let dt = if speed > 0.0 {
                2.0 * (self.grid[k + 1] - self.grid[k]) / speed
            } else {
                0.0
            };
            t.push(t[k] + dt);
        }
        t
    }
}

/// An even grid over `spline`: intervals no longer than `spacing`, at least `fewest` of
/// them, the last point exactly the path's end (L·n/n need not round to L).
pub fn grid(spline: &JointSpline, spacing: f64, fewest: usize) -> Vec<f64> {
    let length = spline.length();
    let intervals = ((length / spacing).ceil() as usize).max(fewest);
    (0..=intervals)
        .map(|k| match k == intervals {
            true => length,
            false => length * k as f64 / intervals as f64,
        })
        .collect()
}

/// The time-optimal ṡ² along `spline` at the points of `grid`, from rest to rest, with
/// the limits at grid point k slowed by the time scale `scale[k]` (1 everywhere for the
/// limits themselves; less where the caller slows down locally).
pub fn parameterize(
    spline: &JointSpline,
    grid: &[f64],
    speed: &Joints,
    accel: &Joints,
    scale: &[f64],
) -> Parameterized {
    let n = grid.len();
    let bounds: Vec<Bounds> = grid
        .iter()
        .zip(scale)
        .map(|(&s, &k)| Bounds::at(&spline.at(s), speed, accel, k))
        .collect();
    // Backward: the largest ṡ² at each point from which the end is reached at rest.
    let mut cap = vec![0.0; n];
    for k in (0..n - 1).rev() {
        let delta = grid[k + 1] - grid[k];
        cap[k] = bounds[k].reaching(delta, cap[k + 1]).largest_x();
    }
    cap[0] = 0.0;
    // Forward: the largest acceleration the caps allow.
    let mut x = vec![0.0; n];
    for k in 0..n - 1 {
        let delta = grid[k + 1] - grid[k];
        let u = bounds[k].reaching(delta, cap[k + 1]).largest_u(x[k]);
        x[k + 1] = (x[k] + 2.0 * delta * u).clamp(0.0, cap[k + 1]);
    }
    Parameterized {
        grid: grid.to_vec(),
        x,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEED: Joints = [3.49, 3.49, 4.54, 6.3, 6.3, 7.85];
    const ACCEL: Joints = [6.98, 6.98, 9.08, 12.6, 12.6, 15.7];

    fn duration(knots: &[Joints], accel: &Joints, spacing: f64) -> f64 {
        let spline = JointSpline::through(knots, &SPEED);
        let grid = grid(&spline, spacing, 1);
        let p = parameterize(&spline, &grid, &SPEED, accel, &vec![1.0; grid.len()]);
        *p.times().last().unwrap()
    }

    /// A straight joint move is a trapezoid in each joint: the slowest joint's.
    fn trapezoid(travel: &Joints, speed: &Joints, accel: &Joints) -> f64 {
        // Along the line, joint i moves travel_i per unit of the line; the line's own speed
        // and acceleration are capped by every joint.
        let v = (0..6)
            .filter(|&i| travel[i] != 0.0)
            .map(|i| speed[i] / travel[i].abs())
            .fold(f64::INFINITY, f64::min);
        let a = (0..6)
            .filter(|&i| travel[i] != 0.0)
            .map(|i| accel[i] / travel[i].abs())
            .fold(f64::INFINITY, f64::min);
        if v * v / a >= 1.0 {
            2.0 / a.sqrt()
        } else {
            1.0 / v + v / a
        }
    }

    #[test]
    fn a_straight_move_takes_the_trapezoid_of_its_own_joints() {
        // The wrist allowed 4× its speed per second: a move led by J1's speed but by J6's
        // acceleration is not held back by J1's ratio of the two.
        let accel = [6.98, 6.98, 9.08, 25.2, 25.2, 31.4];
        for travel in [
            [1.2, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.5, -0.3, 0.2, 1.5, -2.0, 3.0],
            [0.02, 0.0, 0.0, 0.0, 0.0, 0.3],
        ] {
            let exact = trapezoid(&travel, &SPEED, &accel);
            let t = duration(&[[0.0; 6], travel], &accel, 0.005);
            assert!(
                (t / exact - 1.0).abs() < 0.005,
                "{travel:?}: {t} s, exact {exact} s"
            );
        }
    }

    #[test]
    fn no_joint_exceeds_its_limits_at_the_grid_points() {
        let knots: Vec<Joints> = super::super::topp_reference::arc(30);
        let spline = JointSpline::through(&knots, &SPEED);
        let grid = grid(&spline, 0.01, 1);
        let p = parameterize(&spline, &grid, &SPEED, &ACCEL, &vec![1.0; grid.len()]);
        assert_eq!((p.x[0], p.x[p.x.len() - 1]), (0.0, 0.0));
        for k in 0..grid.len() - 1 {
            let point = spline.at(grid[k]);
            let u = (p.x[k + 1] - p.x[k]) / (2.0 * (grid[k + 1] - grid[k]));
            for i in 0..6 {
                let v = point.d1[i] * p.x[k].sqrt();
                let a = point.d1[i] * u + point.d2[i] * p.x[k];
                assert!(v.abs() <= SPEED[i] * (1.0 + 1e-9), "J{} {v} at {k}", i + 1);
                assert!(a.abs() <= ACCEL[i] * (1.0 + 1e-9), "J{} {a} at {k}", i + 1);
            }
        }
    }
}
