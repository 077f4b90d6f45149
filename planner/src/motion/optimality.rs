//! Every move of planned motions timed as fast as its path allows: each corner-free run's
//! time against the independent phase-plane search of [`super::topp_reference`] along the
//! same spline with the same limits, for the default cell's limits and for a wrist allowed
//! four times its speed per second (the limits no longer in one ratio).

use super::tests::motions;
use super::timing::{TimingLimits, runs, time_path};
use super::topp_reference::least_time;
use super::{MoveKind, spline::JointSpline};
use crate::plan::SupportMode;

/// The reference's resolution: stations along a run, levels of ṡ², accelerations tried.
const STATIONS: usize = 100;
const LEVELS: usize = 2000;
const CONTROLS: usize = 20;

/// (kind, timed, reference) of every moving move of the test plans, timed with `limits`
/// (the reference left at 0 without `reference`).
fn compare(
    object: &str,
    limits: impl Fn(&TimingLimits) -> TimingLimits,
    reference: bool,
) -> Vec<(MoveKind, f64, f64)> {
    let (_, cell, found) = motions(object, SupportMode::Mixed);
    assert!(!found.is_empty(), "no motion for {object}");
    let own = TimingLimits {
        speed_rad_s: cell.robot.velocity_limits(),
        accel_rad_s2: cell.params.acceleration_limits_rad_s2,
        // Against a reference of speed and acceleration alone: no jerk limit (the jerk
        // tests measure what one costs).
        jerk_rad_s3: [f64::INFINITY; 6],
        min_interval_s: cell.params.min_waypoint_interval_s,
    };
    let limits = limits(&own);
    let mut out = Vec::new();
    for m in found.iter().flat_map(|motion| &motion.moves) {
        if m.path.len() < 2 {
            continue;
        }
        if !reference {
            let timed = time_path(&m.path, &limits).last().map_or(0.0, |w| w.time_s);
            out.push((m.kind, timed, 0.0));
            continue;
        }
        let timed = time_path(&m.path, &limits).last().map_or(0.0, |w| w.time_s);
        let reference: f64 = runs(&m.path, &limits.speed_rad_s)
            .into_iter()
            .map(|run| {
                let spline = JointSpline::through(run, &limits.speed_rad_s);
                if spline.length() <= 1e-12 {
                    return 0.0;
                }
                least_time(
                    &spline,
                    &limits.speed_rad_s,
                    &limits.accel_rad_s2,
                    STATIONS,
                    LEVELS,
                    CONTROLS,
                )
            })
            .sum();
        out.push((m.kind, timed, reference));
    }
    out
}

fn assert_optimal(label: &str, moves: &[(MoveKind, f64, f64)]) {
    let (timed, reference) = moves
        .iter()
        .fold((0.0, 0.0), |(a, b), m| (a + m.1, b + m.2));
    eprintln!(
        "{label}: {} moves, {timed:.3} s timed, {reference:.3} s reference ({:.4}×)",
        moves.len(),
        timed / reference
    );
    for (kind, t, r) in moves {
        if *r <= 0.0 {
            continue;
        }
        // The reference converges from above (its grid only restricts the motion), so the
        // timing may come out a little under it, never far.
        let ratio = t / r;
        assert!(
            (0.98..1.01).contains(&ratio),
            "{label}: a {} move takes {t:.4} s, the reference {r:.4} s ({ratio:.4}×)",
            kind.name()
        );
    }
}

#[test]
fn every_move_is_within_one_percent_of_the_time_optimal_reference() {
    for object in ["1t1p", "l"] {
        let moves = compare(object, |own| *own, true);
        assert_optimal(&format!("{object}, the cell's limits"), &moves);
    }
}

#[test]
fn a_faster_wrist_is_used_and_still_within_one_percent() {
    // J4–J6 allowed 4× their speed per second instead of 2×.
    let faster = |own: &TimingLimits| TimingLimits {
        accel_rad_s2: std::array::from_fn(|i| {
            if i >= 3 {
                4.0 * own.speed_rad_s[i]
            } else {
                own.accel_rad_s2[i]
            }
        }),
        ..*own
    };
    let moves = compare("1t1p", faster, true);
    assert_optimal("1t1p, wrist 4×", &moves);
    // The faster wrist shortens the motion against the cell's own limits.
    let own: f64 = compare("1t1p", |own| *own, false).iter().map(|m| m.1).sum();
    let fast: f64 = moves.iter().map(|m| m.1).sum();
    assert!(
        fast < own,
        "{fast} s with the faster wrist, {own} s without"
    );
}
