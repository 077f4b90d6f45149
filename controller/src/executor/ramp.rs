//! The trajectory clock's rate, changed only as fast as every joint's acceleration limit
//! allows.
//!
//! The executor follows a segment `q(τ)` on a clock whose rate `s = dτ/dt` the operator's
//! speed override, a hold or a stop changes. The commanded velocity is `q'(τ)·s` and its
//! change over one tick of `dt` is
//!
//! `Δv = q'(τ₀)·s₁ − v₀ + (q'(τ₁) − q'(τ₀))·s₁`, with `τ₁ = τ₀ + s₁·dt`,
//!
//! where the last term lies in `[a_min, a_max]·dt·s₁²` for the range `[a_min, a_max]` of
//! `q''` over `[τ₀, τ₁]` (linear between knots of a cubic Hermite segment, so its extremes
//! are at knots and ends). Asking `|Δv| ≤ A·dt` of every joint bounds `s₁` to an interval;
//! the new rate is the one in it closest to the wanted rate. Holding the rate is always
//! inside when the segment itself keeps the limits (as the segment checks ensure), so the
//! clock never has to speed up or slow down against its will. No ramp time is fixed: a
//! stop is as short as the joints allow.

use cell_ipc::Waypoint;
use cell_ipc::hermite::HermiteCubic;

use crate::driver::Joints;
use crate::trajectory::sample;

/// The motion the clock runs along: the active segment and, when queued, the segment of
/// the same plan that continues it (its clock starts where the first one's ends).
#[derive(Clone, Copy)]
pub(super) struct Path<'a> {
    pub first: &'a [Waypoint],
    pub next: Option<&'a [Waypoint]>,
}

/// The sane bound on a predicted stop: 8 s of ticks at 250 Hz.
pub(super) const MAX_STOP_TICKS: usize = 2000;

/// What a stop from now would take, were it to begin this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct StopPrediction {
    /// Trajectory time the clock covers until it stands (s).
    pub clock_s: f64,
    /// The largest distance any joint travels meanwhile (rad).
    pub travel_rad: f64,
}

impl Path<'_> {
    fn end_s(&self) -> f64 {
        self.first[self.first.len() - 1].time_from_start_s
    }

    /// The segment that holds clock time `t`, and `t` on its clock.
    fn at(&self, t: f64) -> (&[Waypoint], f64) {
        match self.next {
            Some(next) if t > self.end_s() => (next, t - self.end_s()),
            _ => (self.first, t),
        }
    }

    pub fn sample(&self, t: f64) -> (Joints, Joints) {
        let (w, t) = self.at(t);
        let (q, qd, _) = sample(w, t);
        (q, qd)
    }

    /// The least and greatest acceleration of each joint over clock times `[t0, t1]`.
    pub fn acceleration_range(&self, t0: f64, t1: f64) -> (Joints, Joints) {
        let mut lo = [f64::INFINITY; 6];
        let mut hi = [f64::NEG_INFINITY; 6];
        let end = self.end_s();
        accelerations_over(self.first, t0, t1.min(end), &mut lo, &mut hi);
        if let Some(next) = self.next
            && t1 > end
        {
            accelerations_over(next, (t0 - end).max(0.0), t1 - end, &mut lo, &mut hi);
        }
        for j in 0..6 {
            // Held at an end (nothing touched): standing, no acceleration.
            if lo[j] > hi[j] {
                (lo[j], hi[j]) = (0.0, 0.0);
            }
        }
        (lo, hi)
    }
}

/// Widens `lo`/`hi` by the accelerations of `waypoints` over `[t0, t1]` (clipped to the
/// segment; nothing when the span lies outside it).
fn accelerations_over(waypoints: &[Waypoint], t0: f64, t1: f64, lo: &mut Joints, hi: &mut Joints) {
    let first = waypoints[0].time_from_start_s;
    let last = waypoints[waypoints.len() - 1].time_from_start_s;
    let (t0, t1) = (t0.max(first), t1.min(last));
    if t0 > t1 {
        return;
    }
    let start = waypoints
        .partition_point(|w| w.time_from_start_s <= t0)
        .saturating_sub(1);
    for k in start..waypoints.len() - 1 {
        let (a, b) = (&waypoints[k], &waypoints[k + 1]);
        if a.time_from_start_s > t1 {
            break;
        }
        let from = (t0 - a.time_from_start_s).max(0.0);
        let to = (t1 - a.time_from_start_s).min(b.time_from_start_s - a.time_from_start_s);
        for j in 0..6 {
            let cubic = HermiteCubic::new(a, b, j);
            // q'' = 2·c2 + 6·c3·τ is linear: its extremes over [from, to] are the ends.
            for tau in [from, to] {
                let acc = 2.0 * cubic.c2 + 6.0 * cubic.c3 * tau;
                lo[j] = lo[j].min(acc);
                hi[j] = hi[j].max(acc);
            }
        }
    }
}

/// The clock rate for the tick from clock time `t` at rate `s0`, with `v0` commanded last
/// tick: as close to `wanted` (0 … 1) as keeps every joint's velocity change within
/// `acceleration·dt`, and never away from `wanted`.
pub(super) fn next_rate(
    path: Path<'_>,
    t: f64,
    s0: f64,
    wanted: f64,
    v0: &Joints,
    acceleration: &Joints,
    dt: f64,
) -> f64 {
    if wanted == s0 {
        return s0;
    }
    let fastest = s0.max(wanted);
    let (_, qd) = path.sample(t);
    let (a_lo, a_hi) = path.acceleration_range(t, t + dt * fastest);
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for j in 0..6 {
        let budget = acceleration[j] * dt;
        let curve = dt * fastest * fastest;
        // qd·s1 must lie in [below, above].
        let below = v0[j] - budget - a_lo[j].min(0.0) * curve;
        let above = v0[j] + budget - a_hi[j].max(0.0) * curve;
        if qd[j] > 0.0 {
            lo = lo.max(below / qd[j]);
            hi = hi.min(above / qd[j]);
        } else if qd[j] < 0.0 {
            lo = lo.max(above / qd[j]);
            hi = hi.min(below / qd[j]);
        }
    }
    if lo > hi {
        return s0;
    }
    let s1 = wanted.clamp(lo, hi);
    if (s1 - s0) * (wanted - s0) < 0.0 {
        s0
    } else {
        s1
    }
}

/// A stop beginning at clock time `t` at rate `s0` with `v0` commanded, ticked through
/// as the executor would; `None` when it would not stand within [`MAX_STOP_TICKS`].
pub(super) fn predict_stop(
    path: Path<'_>,
    t: f64,
    s0: f64,
    v0: &Joints,
    acceleration: &Joints,
    dt: f64,
) -> Option<StopPrediction> {
    let (start, _) = path.sample(t);
    let (mut t_now, mut s, mut v) = (t, s0, *v0);
    let mut travel: f64 = 0.0;
    for _ in 0..MAX_STOP_TICKS {
        if s == 0.0 {
            return Some(StopPrediction {
                clock_s: t_now - t,
                travel_rad: travel,
            });
        }
        s = next_rate(path, t_now, s, 0.0, &v, acceleration, dt);
        t_now += dt * s;
        let (q, qd) = path.sample(t_now);
        v = qd.map(|x| x * s);
        for j in 0..6 {
            travel = travel.max((q[j] - start[j]).abs());
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One joint moving at constant speed `v` for `duration` seconds (the others still).
    fn cruise(v: f64, duration: f64) -> Vec<Waypoint> {
        (0..=10)
            .map(|k| {
                let t = duration * k as f64 / 10.0;
                let mut w = Waypoint {
                    time_from_start_s: t,
                    ..Waypoint::default()
                };
                w.positions_rad[0] = v * t;
                w.velocities_rad_s[0] = v;
                w
            })
            .collect()
    }

    #[test]
    fn a_stop_at_constant_speed_decelerates_at_the_limit() {
        // 2 rad/s with 4 rad/s² to spend: 0.5 s, 0.5 rad, as v²/2a says.
        let w = cruise(2.0, 10.0);
        let path = Path {
            first: &w,
            next: None,
        };
        let a = [4.0; 6];
        let v0 = [2.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let stop = predict_stop(path, 1.0, 1.0, &v0, &a, 0.004).unwrap();
        assert!((stop.travel_rad - 0.5).abs() < 0.01, "{stop:?}");
        // The clock covers twice the travel's time at full speed: 0.25 s.
        assert!((stop.clock_s - 0.25).abs() < 0.005, "{stop:?}");
        // Each tick changes the speed by at most a·dt.
        let (mut s, mut t, mut v) = (1.0, 1.0, 2.0);
        while s > 0.0 {
            let next = next_rate(path, t, s, 0.0, &[v, 0.0, 0.0, 0.0, 0.0, 0.0], &a, 0.004);
            t += 0.004 * next;
            let v1 = 2.0 * next;
            assert!((v1 - v).abs() <= 4.0 * 0.004 + 1e-12);
            (s, v) = (next, v1);
        }
    }

    #[test]
    fn standing_joints_leave_the_rate_free_and_the_rate_never_turns_away() {
        let w = cruise(0.0, 1.0);
        let path = Path {
            first: &w,
            next: None,
        };
        let a = [4.0; 6];
        assert_eq!(next_rate(path, 0.5, 1.0, 0.3, &[0.0; 6], &a, 0.004), 0.3);
        let w = cruise(1.0, 1.0);
        let path = Path {
            first: &w,
            next: None,
        };
        // Asked to slow down while the last command was slower than the path: it keeps
        // its rate rather than speed up.
        let slow = next_rate(
            path,
            0.5,
            0.5,
            0.0,
            &[0.4, 0.0, 0.0, 0.0, 0.0, 0.0],
            &a,
            0.004,
        );
        assert!(slow <= 0.5);
    }
}
