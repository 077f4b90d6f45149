//! Every move of planned motions timed as fast as its path allows: each corner-free run's
//! time against the phase-plane integration of [`super::topp_reference`] (20 000 steps,
//! its own grid, the limits checked where they are) along the same spline with the same
//! limits, for the default cell's limits and for a wrist allowed four times its speed per
//! second (the limits no longer in one ratio); and that integration against the
//! dynamic-programming search, a method of another kind.

use super::MoveKind;
use super::tests::motions;
use super::timing::{TimingLimits, time_path};
use super::topp_reference::path_time;
use crate::plan::SupportMode;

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
        let timed = time_path(&m.path, &limits).last().map_or(0.0, |w| w.time_s);
        let best = if reference {
            path_time(&m.path, &limits)
        } else {
            0.0
        };
        out.push((m.kind, timed, best));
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
        // The integration is the path's own optimum to within its fine step; the timing
        // meets the limits at its grid points and between its samples, not everywhere on
        // the spline, so it may come out a hair under it, never more.
        let ratio = t / r;
        assert!(
            (0.995..1.01).contains(&ratio),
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

/// The phase-plane dynamic programming (an other method than the integration, with its own
/// stations and levels) agrees with the integration from above on every move of a test
/// plan, within what its coarser resolution costs.
#[test]
fn the_dynamic_programming_reference_agrees_from_above() {
    use super::spline::JointSpline;
    use super::timing::runs;
    use super::topp_reference::{STEPS, integrated_time, least_time};
    let (_, cell, found) = motions("l", SupportMode::Mixed);
    let speed = cell.robot.velocity_limits();
    let accel = cell.params.acceleration_limits_rad_s2;
    let mut compared = 0;
    for m in found
        .iter()
        .flat_map(|f| &f.moves)
        .filter(|m| m.path.len() >= 2)
    {
        for run in runs(&m.path, &speed) {
            let spline = JointSpline::through(run, &speed);
            if spline.length() <= 1e-12 {
                continue;
            }
            let integrated = integrated_time(&spline, &speed, &accel, STEPS);
            let programmed = least_time(&spline, &speed, &accel, 100, 1000, 20);
            let ratio = programmed / integrated;
            assert!(
                (0.999..1.04).contains(&ratio),
                "a {} run: {programmed:.4} s by the programming, {integrated:.4} s integrated",
                m.kind.name()
            );
            compared += 1;
        }
    }
    assert!(compared > 20, "{compared} runs compared");
}
