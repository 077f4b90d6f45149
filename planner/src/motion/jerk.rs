//! Jerk limits by a moving average in time (the FIR filtering of Biagiotti and Melchiorri).
//!
//! A run timed for speed and acceleration alone ([`super::topp`]) switches its acceleration
//! at once. Averaging its motion q(t) over a window of τ seconds,
//!
//!   q_f(t) = 1/τ ∫ q(σ) dσ over [t − τ, t],
//!
//! gives a motion that takes τ longer and whose velocity (q(t) − q(t − τ))/τ and acceleration
//! (q̇(t) − q̇(t − τ))/τ are averages of the original's, so within the same limits, while its
//! jerk (q̈(t) − q̈(t − τ))/τ is bounded by the largest change of acceleration over τ,
//! divided by τ. The window is the shortest that bounds every joint's jerk by its limit. On
//! a straight joint move the average of points of a line is on the line: the path is kept
//! exactly, and where the original is a quadratic between samples the averaged motion is a
//! cubic between the samples and the shifted samples, so the executor's cubic Hermite
//! through them follows it exactly. On the curved run of a straight flange line the average
//! cuts inside the curve by about κ(vτ)²/24, which the tests measure at the flange.

use cell_ipc::hermite::HermiteCubic;

use super::timed::{TimedWaypoint, TimingLimits, knot};
use crate::kinematics::Joints;

/// Fixed-point steps for the window before the bound that always holds is taken.
const WINDOW_STEPS: usize = 8;

/// The motion of `run` (from rest to rest) averaged over the shortest window that keeps
/// every joint within its jerk limit; `run` itself when it does not move.
pub fn limit_jerk(run: &[TimedWaypoint], limits: &TimingLimits) -> Vec<TimedWaypoint> {
    if run.len() < 2 {
        return run.to_vec();
    }
    let pieces = Pieces::of(run);
    let window = pieces.window(&limits.jerk_rad_s3);
    if window <= 0.0 {
        return run.to_vec();
    }
    pieces.averaged(run, window, limits.min_interval_s * 1.01)
}

/// The cubics between a run's samples, per interval and joint, and the integral of the
/// motion up to each sample.
struct Pieces {
    times: Vec<f64>,
    cubics: Vec<[HermiteCubic; 6]>,
    integral: Vec<Joints>,
    first: Joints,
    last: Joints,
}

impl Pieces {
    fn of(run: &[TimedWaypoint]) -> Self {
        let cubics: Vec<[HermiteCubic; 6]> = run
            .windows(2)
            .map(|w| {
                let (a, b) = (knot(&w[0]), knot(&w[1]));
                std::array::from_fn(|j| HermiteCubic::new(&a, &b, j))
            })
            .collect();
        let mut integral = vec![[0.0; 6]];
        for piece in &cubics {
            let before = integral[integral.len() - 1];
            integral.push(std::array::from_fn(|j| {
                before[j] + area(&piece[j], piece[j].h)
            }));
        }
        Self {
            times: run.iter().map(|w| w.time_s).collect(),
            cubics,
            integral,
            first: run[0].positions,
            last: run[run.len() - 1].positions,
        }
    }

    fn end(&self) -> f64 {
        self.times[self.times.len() - 1]
    }

    /// The interval holding `t` (clamped) and the time into it.
    fn locate(&self, t: f64) -> (usize, f64) {
        let k = self
            .times
            .partition_point(|&x| x <= t)
            .clamp(1, self.cubics.len())
            - 1;
        (k, (t - self.times[k]).clamp(0.0, self.cubics[k][0].h))
    }

    /// Position, velocity and acceleration of joint `j` at `t`, held at rest outside the
    /// run. At a sample, `after` picks the interval that starts there (the acceleration
    /// may differ on its two sides).
    fn at(&self, j: usize, t: f64, after: bool) -> (f64, f64, f64) {
        let end = self.end();
        if t < 0.0 || (t == 0.0 && !after) {
            return (self.first[j], 0.0, 0.0);
        }
        if t > end || (t == end && after) {
            return (self.last[j], 0.0, 0.0);
        }
        let (mut k, mut tau) = self.locate(t);
        if !after && tau == 0.0 && k > 0 {
            k -= 1;
            tau = self.cubics[k][j].h;
        }
        let c = &self.cubics[k][j];
        (
            c.position(tau),
            c.velocity(tau),
            2.0 * c.c2 + 6.0 * c.c3 * tau,
        )
    }

    /// ∫ q_j from 0 to `t`, the motion held at rest before and after the run.
    fn integral_to(&self, j: usize, t: f64) -> f64 {
        if t <= 0.0 {
            return self.first[j] * t;
        }
        if t >= self.end() {
            return self.integral[self.integral.len() - 1][j] + self.last[j] * (t - self.end());
        }
        let (k, tau) = self.locate(t);
        self.integral[k][j] + area(&self.cubics[k][j], tau)
    }

    /// The largest |q̈(t) − q̈(t − window)| / limit over the joints and times, in seconds:
    /// the window this one would need.
    fn needed(&self, window: f64, jerk: &Joints) -> f64 {
        let mut worst: f64 = 0.0;
        // Both accelerations are linear between the samples and the shifted samples, so
        // the difference is largest at one of them, on one side or the other.
        let breaks = self.times.iter().flat_map(|&t| [t, t + window]);
        for t in breaks {
            for after in [false, true] {
                for (j, limit) in jerk.iter().enumerate() {
                    let change = self.at(j, t, after).2 - self.at(j, t - window, after).2;
                    worst = worst.max(change.abs() / limit);
                }
            }
        }
        worst
    }

    /// The shortest window found that bounds every joint's jerk.
    fn window(&self, jerk: &Joints) -> f64 {
        // No joint's acceleration can change by more than twice its largest magnitude.
        let mut bound: f64 = 0.0;
        for (j, limit) in jerk.iter().enumerate() {
            for t in &self.times {
                for after in [false, true] {
                    bound = bound.max(2.0 * self.at(j, *t, after).2.abs() / limit);
                }
            }
        }
        let mut window = 0.5 * bound;
        for _ in 0..WINDOW_STEPS {
            if window <= 0.0 {
                return 0.0;
            }
            let needed = self.needed(window, jerk);
            if needed <= window {
                return window;
            }
            window = needed.min(bound);
        }
        bound
    }

    /// The run averaged over `window`, sampled at its samples and its samples shifted by
    /// the window (none closer than `gap`, the ends kept).
    fn averaged(&self, run: &[TimedWaypoint], window: f64, gap: f64) -> Vec<TimedWaypoint> {
        let end = self.end() + window;
        let mut times: Vec<f64> = self.times.iter().flat_map(|&t| [t, t + window]).collect();
        times.sort_by(f64::total_cmp);
        let mut kept = vec![0.0];
        for &t in &times {
            if t - kept[kept.len() - 1] >= gap && end - t >= gap {
                kept.push(t);
            }
        }
        kept.push(end);
        kept.iter()
            .enumerate()
            .map(|(n, &t)| {
                let mut w = TimedWaypoint {
                    time_s: t,
                    gripper: cell_ipc::GripperCommand::Keep,
                    ..run[0]
                };
                for j in 0..6 {
                    w.positions[j] =
                        (self.integral_to(j, t) - self.integral_to(j, t - window)) / window;
                    w.velocities[j] =
                        (self.at(j, t, true).0 - self.at(j, t - window, true).0) / window;
                }
                if n == 0 {
                    w = run[0];
                } else if n == kept.len() - 1 {
                    w.positions = self.last;
                    w.velocities = [0.0; 6];
                }
                w
            })
            .collect()
    }
}

/// ∫ of the cubic from 0 to `tau`.
fn area(c: &HermiteCubic, tau: f64) -> f64 {
    tau * (c.p0 + tau * (c.v0 / 2.0 + tau * (c.c2 / 3.0 + tau * c.c3 / 4.0)))
}
