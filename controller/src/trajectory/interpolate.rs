//! Cubic Hermite interpolation of a segment's waypoints.

pub use cell_ipc::hermite::sample;

#[cfg(test)]
mod tests {
    use super::*;
    use cell_ipc::Waypoint;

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
