//! Time-parameterisation of a joint path within speed and acceleration limits.
//!
//! The path is a polyline of joint configurations. Its parameter s is measured in
//! "seconds at full speed": each piece gets Δs = maxᵢ |Δqᵢ| / vᵢ, so with ṡ ≤ 1 no joint
//! exceeds its speed limit, and with s̈ ≤ minᵢ aᵢ / vᵢ none exceeds its acceleration
//! limit. s(t) follows a trapezoidal (or triangular) profile from rest to rest.

use cell_ipc::GripperCommand;

use crate::kinematics::Joints;

/// A knot of a timed trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedWaypoint {
    pub time_s: f64,
    pub positions: Joints,
    pub velocities: Joints,
    pub gripper: GripperCommand,
    pub gripper_width_m: f64,
}

/// Largest spacing of output samples (s); the executor interpolates between them.
pub const SAMPLE_DT_S: f64 = 0.05;

struct Profile {
    length: f64,
    accel: f64,
    peak: f64,
    t_acc: f64,
    t_total: f64,
}

impl Profile {
    fn new(length: f64, accel: f64) -> Self {
        let full_speed_distance = 1.0 / accel;
        if length >= full_speed_distance {
            let t_acc = 1.0 / accel;
            Self {
                length,
                accel,
                peak: 1.0,
                t_acc,
                t_total: 2.0 * t_acc + (length - full_speed_distance),
            }
        } else {
            let t_acc = (length / accel).sqrt();
            Self {
                length,
                accel,
                peak: accel * t_acc,
                t_acc,
                t_total: 2.0 * t_acc,
            }
        }
    }

    /// (s, ṡ) at time t.
    fn at(&self, t: f64) -> (f64, f64) {
        let t = t.clamp(0.0, self.t_total);
        let cruise_end = self.t_total - self.t_acc;
        if t < self.t_acc {
            (0.5 * self.accel * t * t, self.accel * t)
        } else if t <= cruise_end {
            (
                0.5 * self.accel * self.t_acc * self.t_acc + self.peak * (t - self.t_acc),
                self.peak,
            )
        } else {
            let r = self.t_total - t;
            (self.length - 0.5 * self.accel * r * r, self.accel * r)
        }
    }

    /// The time at which s is reached.
    fn time_of(&self, s: f64) -> f64 {
        let s_acc = 0.5 * self.accel * self.t_acc * self.t_acc;
        if s <= s_acc {
            (2.0 * s / self.accel).sqrt()
        } else if s <= self.length - s_acc {
            self.t_acc + (s - s_acc) / self.peak
        } else {
            self.t_total - (2.0 * (self.length - s).max(0.0) / self.accel).sqrt()
        }
    }
}

/// A knot where some joint's full-speed velocity would change by more than this fraction of
/// its speed limit is a corner: the path stops there instead of turning at speed.
const CORNER_FRACTION: f64 = 0.02;

/// Timed waypoints along `path` from rest to rest, stopping at corners.
pub fn time_path(path: &[Joints], speed: &Joints, accel: &Joints) -> Vec<TimedWaypoint> {
    let tangent = |a: &Joints, b: &Joints| -> Joints {
        let ds = (0..6)
            .map(|i| (b[i] - a[i]).abs() / speed[i])
            .fold(0.0, f64::max);
        if ds <= 0.0 {
            [0.0; 6]
        } else {
            std::array::from_fn(|i| (b[i] - a[i]) / ds)
        }
    };
    let mut runs: Vec<&[Joints]> = Vec::new();
    let mut start = 0;
    for k in 1..path.len().saturating_sub(1) {
        let (before, after) = (
            tangent(&path[k - 1], &path[k]),
            tangent(&path[k], &path[k + 1]),
        );
        if (0..6).any(|i| (after[i] - before[i]).abs() > CORNER_FRACTION * speed[i]) {
            runs.push(&path[start..=k]);
            start = k;
        }
    }
    runs.push(&path[start..]);
    let mut out: Vec<TimedWaypoint> = Vec::new();
    for run in runs {
        let offset = out.last().map_or(0.0, |w| w.time_s);
        let skip = usize::from(!out.is_empty());
        out.extend(
            time_run(run, speed, accel)
                .into_iter()
                .skip(skip)
                .map(|mut w| {
                    w.time_s += offset;
                    w
                }),
        );
    }
    out
}

/// Timed waypoints along a corner-free `path` from rest to rest.
fn time_run(path: &[Joints], speed: &Joints, accel: &Joints) -> Vec<TimedWaypoint> {
    let wp = |t: f64, q: Joints, v: Joints| TimedWaypoint {
        time_s: t,
        positions: q,
        velocities: v,
        gripper: GripperCommand::Keep,
        gripper_width_m: 0.0,
    };
    let pieces: Vec<f64> = path
        .windows(2)
        .map(|w| {
            (0..6)
                .map(|i| (w[1][i] - w[0][i]).abs() / speed[i])
                .fold(0.0, f64::max)
        })
        .collect();
    let length: f64 = pieces.iter().sum();
    if path.len() < 2 || length <= 1e-12 {
        return vec![wp(0.0, path[0], [0.0; 6])];
    }
    let s_accel = (0..6)
        .map(|i| accel[i] / speed[i])
        .fold(f64::INFINITY, f64::min);
    let profile = Profile::new(length, s_accel);
    let knots_s: Vec<f64> = std::iter::once(0.0)
        .chain(pieces.iter().scan(0.0, |s, d| {
            *s += d;
            Some(*s)
        }))
        .collect();

    // Sample times: a uniform grid, the profile's phase changes and every knot.
    let mut times: Vec<f64> = (0..=((profile.t_total / SAMPLE_DT_S).ceil() as usize))
        .map(|k| (k as f64 * SAMPLE_DT_S).min(profile.t_total))
        .collect();
    times.extend([profile.t_acc, profile.t_total - profile.t_acc]);
    times.extend(knots_s.iter().map(|&s| profile.time_of(s)));
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 1e-6);

    times
        .into_iter()
        .map(|t| {
            let (s, s_dot) = profile.at(t);
            let (q, dq_ds) = point_at(path, &pieces, &knots_s, s);
            wp(t, q, std::array::from_fn(|i| dq_ds[i] * s_dot))
        })
        .collect()
}

/// Position and path tangent dq/ds at s; at a knot the tangent is the mean of its pieces'.
fn point_at(path: &[Joints], pieces: &[f64], knots_s: &[f64], s: f64) -> (Joints, Joints) {
    let tangent = |j: usize| -> Joints {
        if pieces[j] <= 0.0 {
            return [0.0; 6];
        }
        std::array::from_fn(|i| (path[j + 1][i] - path[j][i]) / pieces[j])
    };
    let n = pieces.len();
    let j = knots_s[1..]
        .iter()
        .position(|&k| s < k - 1e-12)
        .unwrap_or(n - 1);
    let u = if pieces[j] > 0.0 {
        ((s - knots_s[j]) / pieces[j]).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q: Joints = std::array::from_fn(|i| path[j][i] + u * (path[j + 1][i] - path[j][i]));
    let mut t = tangent(j);
    let at_start_knot = (s - knots_s[j]).abs() < 1e-9 && j > 0;
    if at_start_knot {
        let before = tangent(j - 1);
        t = std::array::from_fn(|i| 0.5 * (t[i] + before[i]));
    }
    (q, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    // The IRB140's speed limits (200, 200, 260, 360, 360, 450 °/s), rounded.
    const SPEED: Joints = [3.49, 3.49, 4.54, 6.3, 6.3, 7.85];
    const ACCEL: Joints = [6.98, 6.98, 9.08, 12.6, 12.6, 15.7];

    #[test]
    fn a_long_move_reaches_but_never_exceeds_the_slowest_joint_speed() {
        let path = [[0.0; 6], [2.0, 0.0, 0.0, 0.0, 0.0, 0.0]];
        let w = time_path(&path, &SPEED, &ACCEL);
        let peak = w.iter().map(|w| w.velocities[0].abs()).fold(0.0, f64::max);
        assert!((peak - SPEED[0]).abs() < 1e-9, "{peak}");
        assert_eq!(w.first().unwrap().velocities, [0.0; 6]);
        assert!(w.last().unwrap().velocities.iter().all(|v| v.abs() < 1e-9));
        assert!((w.last().unwrap().positions[0] - 2.0).abs() < 1e-12);
        // Trapezoid: 2 s²·a/v accelerations plus the cruise at full speed.
        let t = w.last().unwrap().time_s;
        assert!(
            (t - (2.0 / SPEED[0] + SPEED[0] / ACCEL[0])).abs() < 1e-9,
            "{t}"
        );
    }

    #[test]
    fn accelerations_between_samples_stay_within_limits() {
        let path = [
            [0.0; 6],
            [0.3, -0.2, 0.5, 1.0, -0.4, 2.0],
            [0.35, -0.2, 0.55, 1.0, -0.4, 2.1],
        ];
        let w = time_path(&path, &SPEED, &ACCEL);
        for pair in w.windows(2) {
            let dt = pair[1].time_s - pair[0].time_s;
            assert!(dt > 0.0);
            for i in 0..6 {
                assert!(pair[1].velocities[i].abs() <= SPEED[i] + 1e-9);
                let a = (pair[1].velocities[i] - pair[0].velocities[i]) / dt;
                assert!(
                    a.abs() <= ACCEL[i] * 1.05 + 1e-6,
                    "joint {i}: {a} over {dt} s"
                );
            }
        }
    }
}
