//! What a segment's waypoints mean between the knots: each joint follows the cubic
//! Hermite polynomial through the two neighbouring knots' positions and velocities (as
//! ROS 2's joint_trajectory_controller interpolates). The executor samples it, checks
//! it against the limits, and the planner checks its segments with the same cubic.

use crate::messages::Waypoint;

/// One joint's motion between two knots, as a polynomial in the time τ since the first:
/// q(τ) = p0 + v0·τ + c2·τ² + c3·τ³ for τ in [0, h].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HermiteCubic {
    pub p0: f64,
    pub v0: f64,
    pub c2: f64,
    pub c3: f64,
    /// Length of the interval (s).
    pub h: f64,
}

impl HermiteCubic {
    /// Joint `j` between knots `a` and `b`.
    pub fn new(a: &Waypoint, b: &Waypoint, j: usize) -> Self {
        let h = b.time_from_start_s - a.time_from_start_s;
        let (p0, p1, v0, v1) = (
            a.positions_rad[j],
            b.positions_rad[j],
            a.velocities_rad_s[j],
            b.velocities_rad_s[j],
        );
        let slope = (p1 - p0) / h;
        Self {
            p0,
            v0,
            c2: (3.0 * slope - 2.0 * v0 - v1) / h,
            c3: (v0 + v1 - 2.0 * slope) / (h * h),
            h,
        }
    }

    pub fn position(&self, tau: f64) -> f64 {
        self.p0 + tau * (self.v0 + tau * (self.c2 + tau * self.c3))
    }

    pub fn velocity(&self, tau: f64) -> f64 {
        self.v0 + tau * (2.0 * self.c2 + 3.0 * tau * self.c3)
    }

    /// The acceleration at both ends; it is linear in τ, so these are its extremes.
    pub fn end_accelerations(&self) -> [f64; 2] {
        let a0 = 2.0 * self.c2;
        [a0, a0 + 6.0 * self.c3 * self.h]
    }

    /// The time strictly inside the interval where the speed peaks, if any.
    pub fn speed_peak_time(&self) -> Option<f64> {
        if self.c3 == 0.0 {
            return None;
        }
        let tau = -self.c2 / (3.0 * self.c3);
        (tau > 0.0 && tau < self.h).then_some(tau)
    }

    /// Times strictly inside the interval where the velocity is zero (position extrema).
    pub fn stationary_times(&self) -> [Option<f64>; 2] {
        let (a, b, c) = (3.0 * self.c3, 2.0 * self.c2, self.v0);
        let inside = |t: f64| (t > 0.0 && t < self.h).then_some(t);
        if a.abs() <= 1e-12 * (b.abs() + c.abs() / self.h).max(f64::MIN_POSITIVE) {
            if b == 0.0 {
                return [None, None];
            }
            return [inside(-c / b), None];
        }
        let discriminant = b * b - 4.0 * a * c;
        if discriminant < 0.0 {
            return [None, None];
        }
        // The numerically stable pair of roots.
        let q = -0.5 * (b + b.signum() * discriminant.sqrt());
        let r1 = q / a;
        let r2 = if q != 0.0 { c / q } else { r1 };
        [inside(r1), inside(r2)]
    }
}

/// Positions and velocities at `t` seconds from the segment start (held at the ends), and
/// the index of the waypoint interval `t` falls in.
pub fn sample(waypoints: &[Waypoint], t: f64) -> ([f64; 6], [f64; 6], usize) {
    let last = waypoints.len() - 1;
    if t <= waypoints[0].time_from_start_s {
        return (waypoints[0].positions_rad, waypoints[0].velocities_rad_s, 0);
    }
    if t >= waypoints[last].time_from_start_s {
        return (
            waypoints[last].positions_rad,
            waypoints[last].velocities_rad_s,
            last,
        );
    }
    // Binary search: the interval [k, k+1] containing t.
    let k = waypoints.partition_point(|w| w.time_from_start_s <= t) - 1;
    let (a, b) = (&waypoints[k], &waypoints[k + 1]);
    let tau = t - a.time_from_start_s;
    let mut q = [0.0; 6];
    let mut qd = [0.0; 6];
    for j in 0..6 {
        // The same cubic the checks bound: one definition of what the waypoints mean
        // between the knots, for the executor that follows them and the planner that
        // replaces them.
        let cubic = HermiteCubic::new(a, b, j);
        q[j] = cubic.position(tau);
        qd[j] = cubic.velocity(tau);
    }
    (q, qd, k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn knot(t: f64, q: f64, v: f64) -> Waypoint {
        Waypoint {
            time_from_start_s: t,
            positions_rad: [q; 6],
            velocities_rad_s: [v; 6],
            ..Waypoint::default()
        }
    }

    #[test]
    fn reproduces_a_cubic_and_finds_its_extrema() {
        // q(t) = (t − 1)³ − 3(t − 1) on [0, 3]: q' = 3(t − 1)² − 3, zero at t = 0 and 2.
        let q = |t: f64| (t - 1.0).powi(3) - 3.0 * (t - 1.0);
        let v = |t: f64| 3.0 * (t - 1.0).powi(2) - 3.0;
        let (a, b) = (knot(0.5, q(0.5), v(0.5)), knot(3.0, q(3.0), v(3.0)));
        let c = HermiteCubic::new(&a, &b, 2);
        for tau in [0.0, 0.7, 1.9, 2.5] {
            assert!((c.position(tau) - q(0.5 + tau)).abs() < 1e-12);
            assert!((c.velocity(tau) - v(0.5 + tau)).abs() < 1e-12);
        }
        let stationary: Vec<f64> = c.stationary_times().into_iter().flatten().collect();
        assert_eq!(stationary.len(), 1);
        assert!((stationary[0] - 1.5).abs() < 1e-12, "{stationary:?}");
        // q'' = 6(t − 1): −3 at t = 0.5, 12 at t = 3; the speed peaks (q'' = 0) at t = 1.
        let [a0, a1] = c.end_accelerations();
        assert!((a0 + 3.0).abs() < 1e-12 && (a1 - 12.0).abs() < 1e-12);
        assert!((c.speed_peak_time().unwrap() - 0.5).abs() < 1e-12);
    }
}
