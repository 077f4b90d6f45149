//! Cubic Hermite interpolation of a segment's waypoints.

use cell_ipc::Waypoint;
use cell_ipc::hermite::HermiteCubic;

use crate::driver::Joints;

/// Positions and velocities at `t` seconds from the segment start (held at the ends), and
/// the index of the waypoint interval `t` falls in.
pub fn sample(waypoints: &[Waypoint], t: f64) -> (Joints, Joints, usize) {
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
        // The same cubic the checks bound (cell_ipc::hermite): one definition of what
        // the waypoints mean between the knots.
        let cubic = HermiteCubic::new(a, b, j);
        q[j] = cubic.position(tau);
        qd[j] = cubic.velocity(tau);
    }
    (q, qd, k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wp(t: f64, q: f64, v: f64) -> Waypoint {
        Waypoint {
            time_from_start_s: t,
            positions_rad: [q; 6],
            velocities_rad_s: [v; 6],
            ..Waypoint::default()
        }
    }

    #[test]
    fn reproduces_a_cubic_exactly_and_holds_the_ends() {
        // q(t) = t³ on [0, 2]: q' = 3t².
        let points = [wp(0.0, 0.0, 0.0), wp(1.0, 1.0, 3.0), wp(2.0, 8.0, 12.0)];
        for t in [0.25, 0.5, 1.3, 1.9] {
            let (q, qd, _) = sample(&points, t);
            assert!((q[0] - t * t * t).abs() < 1e-12, "t = {t}");
            assert!((qd[3] - 3.0 * t * t).abs() < 1e-12, "t = {t}");
        }
        assert_eq!(sample(&points, -1.0).0, [0.0; 6]);
        assert_eq!(sample(&points, 5.0).0, [8.0; 6]);
        assert_eq!(sample(&points, 1.5).2, 1);
    }
}
