//! Time-parameterisation of a joint path within speed and acceleration limits.
//!
//! The path is a polyline of joint configurations. Its parameter s is measured in
//! "seconds at full speed": each piece gets Δs = maxᵢ |Δqᵢ| / vᵢ, so with ṡ ≤ 1 no joint
//! exceeds its speed limit, and with s̈ ≤ minᵢ aᵢ / vᵢ none exceeds its acceleration
//! limit. s(t) follows a trapezoidal (or triangular) profile from rest to rest.

use cell_ipc::hermite::HermiteCubic;
use cell_ipc::{GripperCommand, Waypoint};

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

/// How the executor will run the waypoints: its shortest waypoint interval and its limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingLimits {
    pub speed_rad_s: Joints,
    pub accel_rad_s2: Joints,
    /// No two waypoints closer in time than this (s).
    pub min_interval_s: f64,
}

/// Timed waypoints along `path` from rest to rest, stopping at corners.
pub fn time_path(path: &[Joints], limits: &TimingLimits) -> Vec<TimedWaypoint> {
    let speed = &limits.speed_rad_s;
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
        out.extend(time_run(run, limits).into_iter().skip(skip).map(|mut w| {
            w.time_s += offset;
            w
        }));
    }
    out
}

/// Timed waypoints along a corner-free `path` from rest to rest.
/// The least time (s) of each piece of `path` at the joint speed limits `speed`: its
/// largest joint travel over that joint's limit.
pub fn least_times(path: &[Joints], speed: &Joints) -> Vec<f64> {
    path.windows(2)
        .map(|w| {
            (0..6)
                .map(|i| (w[1][i] - w[0][i]).abs() / speed[i])
                .fold(0.0, f64::max)
        })
        .collect()
}

fn time_run(path: &[Joints], limits: &TimingLimits) -> Vec<TimedWaypoint> {
    let (speed, accel) = (&limits.speed_rad_s, &limits.accel_rad_s2);
    let wp = |t: f64, q: Joints, v: Joints| TimedWaypoint {
        time_s: t,
        positions: q,
        velocities: v,
        gripper: GripperCommand::Keep,
        gripper_width_m: 0.0,
    };
    let pieces = least_times(path, speed);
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
    // A little over the executor's minimum, so differences taken later still pass.
    let times = thin(&times, limits.min_interval_s * 1.01);

    let mut out: Vec<TimedWaypoint> = times
        .into_iter()
        .map(|t| {
            let (s, s_dot) = profile.at(t);
            let (q, dq_ds) = point_at(path, &pieces, &knots_s, s);
            wp(t, q, std::array::from_fn(|i| dq_ds[i] * s_dot))
        })
        .collect();
    slow_to_fit(&mut out, limits);
    out
}

/// Sorted `times` with none closer than `gap` to the one kept before it; the first and
/// the last are always kept (the run starts and ends at rest there).
fn thin(times: &[f64], gap: f64) -> Vec<f64> {
    let (Some(&first), Some(&last)) = (times.first(), times.last()) else {
        return Vec::new();
    };
    let mut kept = vec![first];
    for &t in &times[1..] {
        if t - kept[kept.len() - 1] >= gap {
            kept.push(t);
        }
    }
    while kept.len() > 1 && last - kept[kept.len() - 1] < gap {
        kept.pop();
    }
    if last > first {
        kept.push(last);
    }
    kept
}

/// The wire's knot of a timed waypoint (for the cubic the executor follows).
fn knot(w: &TimedWaypoint) -> Waypoint {
    Waypoint {
        time_from_start_s: w.time_s,
        positions_rad: w.positions,
        velocities_rad_s: w.velocities,
        ..Waypoint::default()
    }
}

/// Slows a run down uniformly (time × k, velocities ÷ k) until what the executor
/// follows between the samples, the cubic Hermite through them, keeps within the speed
/// and acceleration limits, and its samples lie the minimum interval apart. The profile
/// bounds only the acceleration along the path; on a curved path (a straight line of the
/// flange is one in joint space) the turning adds ṡ² · d²q/ds², and where a sample's
/// velocity averages two path pieces the cubic adds its own. Slowing by k divides both
/// by k².
fn slow_to_fit(run: &mut [TimedWaypoint], limits: &TimingLimits) {
    let mut k: f64 = 1.0;
    for pair in run.windows(2) {
        let (a, b) = (knot(&pair[0]), knot(&pair[1]));
        k = k.max(limits.min_interval_s * 1.01 / (b.time_from_start_s - a.time_from_start_s));
        for j in 0..6 {
            let cubic = HermiteCubic::new(&a, &b, j);
            let accel = cubic.end_accelerations().map(f64::abs);
            k = k.max((accel[0].max(accel[1]) / limits.accel_rad_s2[j]).sqrt());
            if let Some(tau) = cubic.speed_peak_time() {
                k = k.max(cubic.velocity(tau).abs() / limits.speed_rad_s[j]);
            }
        }
    }
    // The executor allows for rounding (1e-6 of a limit); a factor this close to 1 is that.
    if k > 1.0 + 1e-9 {
        for w in run {
            w.time_s *= k;
            w.velocities = w.velocities.map(|v| v / k);
        }
    }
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
    const LIMITS: TimingLimits = TimingLimits {
        speed_rad_s: SPEED,
        accel_rad_s2: ACCEL,
        min_interval_s: 0.001,
    };

    #[test]
    fn a_long_move_reaches_but_never_exceeds_the_slowest_joint_speed() {
        let path = [[0.0; 6], [2.0, 0.0, 0.0, 0.0, 0.0, 0.0]];
        let w = time_path(&path, &LIMITS);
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
        let w = time_path(&path, &LIMITS);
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

    /// What the executor checks of each interval: gap, the cubic's acceleration and peak
    /// speed.
    fn assert_executable(w: &[TimedWaypoint]) {
        for pair in w.windows(2) {
            let (a, b) = (knot(&pair[0]), knot(&pair[1]));
            assert!(b.time_from_start_s - a.time_from_start_s >= LIMITS.min_interval_s);
            for j in 0..6 {
                let cubic = HermiteCubic::new(&a, &b, j);
                for acc in cubic.end_accelerations() {
                    assert!(acc.abs() <= ACCEL[j] * (1.0 + 1e-6), "J{} {acc}", j + 1);
                }
                if let Some(tau) = cubic.speed_peak_time() {
                    assert!(cubic.velocity(tau).abs() <= SPEED[j] * (1.0 + 1e-6));
                }
            }
        }
    }

    #[test]
    fn a_dense_curved_path_is_executable_as_the_executor_interpolates_it() {
        // 0.2 mrad steps around an arc in J1/J2 with J4 drifting: knots crowd the
        // profile's samples and every knot's velocity averages two directions.
        let path: Vec<Joints> = (0..=2000)
            .map(|k| {
                let u = k as f64 / 2000.0;
                [
                    0.4 * (2.0 * u).sin(),
                    0.3 * (1.0 - (2.0 * u).cos()),
                    0.0,
                    0.2 * u,
                    0.0,
                    0.0,
                ]
            })
            .collect();
        let w = time_path(&path, &LIMITS);
        assert_executable(&w);
        let last = w.last().unwrap();
        assert_eq!(last.velocities, [0.0; 6]);
        assert_eq!(last.positions, path[2000]);
        // The arc's turning at full speed needs about 40 rad/s² of J2: the run is slowed
        // to keep it within 6.98, so it takes longer than the bare profile.
        let length: f64 = path
            .windows(2)
            .map(|p| {
                (0..6)
                    .map(|i| (p[1][i] - p[0][i]).abs() / SPEED[i])
                    .fold(0.0, f64::max)
            })
            .sum();
        let bare = Profile::new(length, ACCEL[0] / SPEED[0]).t_total;
        assert!(
            last.time_s > 1.5 * bare,
            "{} s for a {bare} s profile",
            last.time_s
        );
    }

    #[test]
    fn thinning_keeps_both_ends_and_the_gap() {
        let t = thin(&[0.0, 0.0004, 0.001, 0.0015, 0.5, 0.9995, 1.0], 0.001);
        assert_eq!(t, [0.0, 0.001, 0.5, 1.0]);
    }
}
