//! Time-parameterisation of a joint path within speed and acceleration limits.
//!
//! The path is a polyline of joint configurations, split at its corners (where the arm
//! must stop to turn). Each corner-free run is the cubic spline through its knots
//! ([`super::spline`]), timed from rest to rest as fast as each joint's own limits allow
//! ([`super::topp`]), and sampled at the grid points of that timing, where the executor's
//! cubic Hermite between two samples follows it; where the cubic would still overshoot a
//! limit, only that stretch is slowed.

use cell_ipc::GripperCommand;
use cell_ipc::hermite::HermiteCubic;

use super::jerk;
use super::spline::JointSpline;
use super::timed::knot;
pub use super::timed::{TimedWaypoint, TimingLimits};
use super::topp;
use crate::kinematics::Joints;

/// A knot where some joint's full-speed velocity would change by more than this fraction of
/// its speed limit is a corner: the path stops there instead of turning at speed.
const CORNER_FRACTION: f64 = 0.02;

/// Timed waypoints along `path` from rest to rest, stopping at corners.
pub fn time_path(path: &[Joints], limits: &TimingLimits) -> Vec<TimedWaypoint> {
    let runs = runs(path, &limits.speed_rad_s);
    let mut out: Vec<TimedWaypoint> = Vec::new();
    for run in runs {
        let offset = out.last().map_or(0.0, |w| w.time_s);
        let skip = usize::from(!out.is_empty());
        let mut timed = jerk::limit_jerk(&time_run(run, limits), limits);
        // What the executor follows between the samples, checked once more with the jerk;
        // the averaging keeps within the limits, so this slows nothing but for rounding.
        slow_to_fit(&mut timed, limits, true);
        out.extend(timed.into_iter().skip(skip).map(|mut w| {
            w.time_s += offset;
            w
        }));
    }
    out
}

/// `path` split at its corners: the stretches timed each from rest to rest.
pub fn runs<'p>(path: &'p [Joints], speed: &Joints) -> Vec<&'p [Joints]> {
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
    runs
}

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
    let speed = &limits.speed_rad_s;
    let spline = JointSpline::through(path, speed);
    if spline.length() <= 1e-12 {
        return vec![still(path[0])];
    }
    let mut grid = Grid::even(&spline);
    // Where what the executor follows between two samples (the cubic Hermite through
    // them) would overshoot a limit, the grid is made finer there (the cubic follows a
    // curving path better over a shorter interval), and where it is as fine as it goes,
    // that stretch alone is slowed; the path is timed again, and a few passes settle it.
    let mut run = Vec::new();
    for _ in 0..LOCAL_PASSES {
        let timed = topp::parameterize(
            &spline,
            &grid.points,
            speed,
            &limits.accel_rad_s2,
            &grid.scale,
        );
        let (samples, at) = sample(&spline, &timed, limits);
        run = samples;
        let mut settled = true;
        let mut split = vec![false; grid.points.len() - 1];
        let mut drop = vec![false; grid.points.len()];
        for (k, pair) in run.windows(2).enumerate() {
            let over = overshoot(&pair[0], &pair[1], limits, false);
            if over <= 1.0 + 1e-9 {
                continue;
            }
            settled = false;
            let (from, to) = (at[k], at[k + 1]);
            // One grid interval, long enough that its halves are still two samples:
            // halved, a few times at most; else that stretch is slowed.
            let splits = to == from + 1
                && grid.depth[from] < MAX_REFINEMENTS
                && pair[1].time_s - pair[0].time_s > 4.0 * limits.min_interval_s;
            if to > from + 1 {
                // Grid points too close in time to be samples of their own: the cubic
                // spans two of the grid's intervals, and a change of s̈ between them.
                // Those points are dropped, so the samples and the grid agree again.
                drop[from + 1..to].fill(true);
            } else if splits {
                split[from] = true;
            } else {
                for g in &mut grid.scale[from..=to] {
                    *g = g.min(1.0 / (over * (1.0 + SLOW_MARGIN)));
                }
            }
        }
        if settled {
            return run;
        }
        grid.refine(&split, &drop);
    }
    // What the passes left is slowed as a whole.
    slow_to_fit(&mut run, limits, false);
    run
}

/// The grid of the time-optimal parameterisation: no coarser than this much of the path's
/// parameter (about 10 ms of the fastest joint move at full speed) per interval ...
const GRID_SPACING: f64 = 0.0025;
/// ... and at least this many intervals on a short path.
const MIN_GRID_INTERVALS: usize = 100;
/// More knots than this within one grid interval, and a change of the path's curvature
/// d²q/ds² across it by more than this fraction of it: the path turns there within less
/// than the grid resolves, and the grid is made finer.
const DENSE_KNOTS: usize = 8;
const CURVATURE_CHANGE: f64 = 0.1;
/// Passes of local refinement and slow-down before the rest is slowed as a whole.
const LOCAL_PASSES: usize = 8;
/// How many times one interval of the even grid may be halved where the executor's cubic
/// would overshoot, before that stretch is slowed instead.
const MAX_REFINEMENTS: u8 = 2;
/// How much more than an overshoot a stretch is slowed by, so the next pass need not
/// come back for rounding.
const SLOW_MARGIN: f64 = 1e-3;

/// The grid a run is timed over: even at first, finer where the samples needed it, and
/// the time scale of the limits at each point (1 but where a stretch is slowed).
struct Grid {
    points: Vec<f64>,
    scale: Vec<f64>,
    /// How many times each interval's stretch of the even grid was halved.
    depth: Vec<u8>,
}

impl Grid {
    /// The even grid over `spline`, halved (as often as an overshoot may halve it) where
    /// the path's curvature changes within an interval by more than a fraction of itself:
    /// where a blended corner begins to turn.
    fn even(spline: &JointSpline) -> Self {
        let points = topp::grid(spline, GRID_SPACING, MIN_GRID_INTERVALS);
        let n = points.len();
        let mut grid = Self {
            points,
            scale: vec![1.0; n],
            depth: vec![0; n - 1],
        };
        let knots = spline.knots();
        // No interval can hold more knots than the path has: nothing to look at (a straight
        // joint move, a Cartesian line), as on most runs.
        if knots.len() <= DENSE_KNOTS {
            return grid;
        }
        for _ in 0..MAX_REFINEMENTS {
            let points = &grid.points;
            let split: Vec<bool> = points
                .windows(2)
                .map(|w| {
                    let inside = knots
                        .partition_point(|&s| s < w[1])
                        .saturating_sub(knots.partition_point(|&s| s <= w[0]));
                    if inside <= DENSE_KNOTS {
                        return false;
                    }
                    let (a, b) = (spline.at(w[0]).d2, spline.at(w[1]).d2);
                    let size = (0..6)
                        .map(|i| a[i].abs().max(b[i].abs()))
                        .fold(0.0, f64::max);
                    let change = (0..6).map(|i| (b[i] - a[i]).abs()).fold(0.0, f64::max);
                    change > CURVATURE_CHANGE * size
                })
                .collect();
            let keep_all = vec![false; points.len()];
            grid.refine(&split, &keep_all);
        }
        grid
    }

    /// Drops the inner points `drop` marks and halves the intervals `split` marks (an
    /// interval losing an end is not halved); a new point's scale is the slower of its
    /// neighbours', a merged interval's depth the deeper of its parts'.
    fn refine(&mut self, split: &[bool], drop: &[bool]) {
        let n = self.points.len();
        if !split.contains(&true) && !drop.contains(&true) {
            return;
        }
        let kept = |k: usize| k == 0 || k == n - 1 || !drop[k];
        let mut grid = Self {
            points: Vec::with_capacity(2 * n),
            scale: Vec::with_capacity(2 * n),
            depth: Vec::with_capacity(2 * n),
        };
        let mut depth = 0;
        for (k, &halve) in split.iter().enumerate().take(n - 1) {
            depth = depth.max(self.depth[k]);
            if kept(k) {
                grid.points.push(self.points[k]);
                grid.scale.push(self.scale[k]);
            }
            if !kept(k + 1) {
                continue;
            }
            if halve && kept(k) {
                grid.points
                    .push(0.5 * (self.points[k] + self.points[k + 1]));
                grid.scale.push(self.scale[k].min(self.scale[k + 1]));
                grid.depth.extend([depth + 1; 2]);
            } else {
                grid.depth.push(depth);
            }
            depth = 0;
        }
        grid.points.push(self.points[n - 1]);
        grid.scale.push(self.scale[n - 1]);
        *self = grid;
    }
}

/// The arm at rest at `q`.
fn still(q: Joints) -> TimedWaypoint {
    TimedWaypoint {
        time_s: 0.0,
        positions: q,
        velocities: [0.0; 6],
        gripper: GripperCommand::Keep,
        gripper_width_m: 0.0,
    }
}

/// The timed path at its grid points, none closer than the executor's shortest interval
/// (the first and last kept), and the grid index each sample came from.
fn sample(
    spline: &JointSpline,
    timed: &topp::Parameterized,
    limits: &TimingLimits,
) -> (Vec<TimedWaypoint>, Vec<usize>) {
    let times = timed.times();
    let shortest = limits.min_interval_s * 1.01;
    let last = times.len() - 1;
    let mut kept: Vec<usize> = vec![0];
    for k in 1..last {
        if times[k] - times[kept[kept.len() - 1]] >= shortest && times[last] - times[k] >= shortest
        {
            kept.push(k);
        }
    }
    kept.push(last);
    let samples = kept
        .iter()
        .map(|&k| {
            let p = spline.at(timed.grid[k]);
            let s_dot = timed.x[k].sqrt();
            TimedWaypoint {
                time_s: times[k],
                velocities: if k == last {
                    [0.0; 6]
                } else {
                    p.d1.map(|d| d * s_dot)
                },
                ..still(p.q)
            }
        })
        .collect();
    (samples, kept)
}

/// By how much the cubic Hermite from `a` to `b` exceeds the limits (the jerk limit too
/// with `jerk`) as a time scale: the factor by which slowing it down (time × k) brings it
/// within them. Slowing by k divides a cubic's speed by k, its acceleration by k² and its
/// jerk by k³.
fn overshoot(a: &TimedWaypoint, b: &TimedWaypoint, limits: &TimingLimits, jerk: bool) -> f64 {
    let (a, b) = (knot(a), knot(b));
    let mut k: f64 = limits.min_interval_s * 1.01 / (b.time_from_start_s - a.time_from_start_s);
    for j in 0..6 {
        let cubic = HermiteCubic::new(&a, &b, j);
        let accel = cubic.end_accelerations().map(f64::abs);
        k = k.max((accel[0].max(accel[1]) / limits.accel_rad_s2[j]).sqrt());
        if let Some(tau) = cubic.speed_peak_time() {
            k = k.max(cubic.velocity(tau).abs() / limits.speed_rad_s[j]);
        }
        if jerk {
            k = k.max((6.0 * cubic.c3.abs() / limits.jerk_rad_s3[j]).cbrt());
        }
    }
    k
}

/// Slows a run down uniformly (time × k, velocities ÷ k) by the largest overshoot of its
/// intervals (with or without the jerk), which brings every one within the limits.
fn slow_to_fit(run: &mut [TimedWaypoint], limits: &TimingLimits, jerk: bool) {
    let k = run
        .windows(2)
        .map(|pair| overshoot(&pair[0], &pair[1], limits, jerk))
        .fold(1.0, f64::max);
    // The executor allows for rounding (1e-6 of a limit); a factor this close to 1 is that.
    if k > 1.0 + 1e-9 {
        for w in run {
            w.time_s *= k;
            w.velocities = w.velocities.map(|v| v / k);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The IRB140's speed limits (200, 200, 260, 360, 360, 450 °/s), rounded.
    const SPEED: Joints = [3.49, 3.49, 4.54, 6.3, 6.3, 7.85];
    const ACCEL: Joints = [6.98, 6.98, 9.08, 12.6, 12.6, 15.7];
    const JERK: Joints = [349.0, 349.0, 454.0, 628.0, 628.0, 785.0];
    const LIMITS: TimingLimits = TimingLimits {
        speed_rad_s: SPEED,
        accel_rad_s2: ACCEL,
        jerk_rad_s3: JERK,
        min_interval_s: 0.001,
    };
    const NO_JERK: TimingLimits = TimingLimits {
        jerk_rad_s3: [f64::INFINITY; 6],
        ..LIMITS
    };

    #[test]
    fn a_long_move_reaches_but_never_exceeds_the_slowest_joint_speed() {
        let path = [[0.0; 6], [2.0, 0.0, 0.0, 0.0, 0.0, 0.0]];
        // Trapezoid: 2 s²·a/v accelerations plus the cruise at full speed; the grid's
        // interval where the cruise begins costs a little. With the jerk limited, each
        // change of acceleration takes a/j = 20 ms more, and the rounding of the samples
        // where the averaged motion changes its jerk a little more.
        let exact = 2.0 / SPEED[0] + SPEED[0] / ACCEL[0];
        for (limits, least, most) in [
            (NO_JERK, exact, exact * 1.005),
            (LIMITS, exact + 0.02, (exact + 0.02) * 1.01),
        ] {
            let w = time_path(&path, &limits);
            let peak = w.iter().map(|w| w.velocities[0].abs()).fold(0.0, f64::max);
            assert!(peak <= SPEED[0] + 1e-9 && peak > 0.99 * SPEED[0], "{peak}");
            assert_eq!(w.first().unwrap().velocities, [0.0; 6]);
            assert!(w.last().unwrap().velocities.iter().all(|v| v.abs() < 1e-9));
            assert!((w.last().unwrap().positions[0] - 2.0).abs() < 1e-12);
            let t = w.last().unwrap().time_s;
            assert!(t >= least - 1e-9 && t < most, "{t} s, exact {least} s");
            assert_executable(&w, &limits);
        }
    }

    #[test]
    fn accelerations_between_samples_stay_within_limits() {
        let path = [
            [0.0; 6],
            [0.3, -0.2, 0.5, 1.0, -0.4, 2.0],
            [0.35, -0.2, 0.55, 1.0, -0.4, 2.1],
        ];
        let w = time_path(&path, &LIMITS);
        assert_executable(&w, &LIMITS);
        for pair in w.windows(2) {
            let dt = pair[1].time_s - pair[0].time_s;
            for (i, limit) in ACCEL.iter().enumerate() {
                let a = (pair[1].velocities[i] - pair[0].velocities[i]) / dt;
                assert!(
                    a.abs() <= limit * (1.0 + 1e-6),
                    "joint {i}: {a} over {dt} s"
                );
            }
        }
    }

    /// What the executor checks of each interval: gap, the cubic's acceleration, peak
    /// speed and jerk; and, which it does not, that the acceleration changes across a
    /// sample by no more than the jerk limit allows over the shortest interval.
    fn assert_executable(w: &[TimedWaypoint], limits: &TimingLimits) {
        let mut before: Option<Joints> = None;
        for pair in w.windows(2) {
            let (a, b) = (knot(&pair[0]), knot(&pair[1]));
            assert!(b.time_from_start_s - a.time_from_start_s >= limits.min_interval_s);
            let mut ends = [0.0; 6];
            for j in 0..6 {
                let cubic = HermiteCubic::new(&a, &b, j);
                let [first, last] = cubic.end_accelerations();
                for acc in [first, last] {
                    assert!(
                        acc.abs() <= limits.accel_rad_s2[j] * (1.0 + 1e-6),
                        "J{} {acc}",
                        j + 1
                    );
                }
                if let Some(tau) = cubic.speed_peak_time() {
                    assert!(cubic.velocity(tau).abs() <= limits.speed_rad_s[j] * (1.0 + 1e-6));
                }
                let jerk = 6.0 * cubic.c3;
                assert!(
                    jerk.abs() <= limits.jerk_rad_s3[j] * (1.0 + 1e-6),
                    "J{} {jerk}",
                    j + 1
                );
                if let Some(before) = before
                    && limits.jerk_rad_s3[j].is_finite()
                {
                    let jump = (first - before[j]).abs();
                    assert!(
                        jump <= limits.jerk_rad_s3[j] * limits.min_interval_s,
                        "J{}: the acceleration jumps by {jump} at {} s",
                        j + 1,
                        a.time_from_start_s
                    );
                }
                ends[j] = last;
            }
            before = Some(ends);
        }
    }

    #[test]
    fn a_dense_curved_path_is_executable_as_the_executor_interpolates_it() {
        // 0.2 mrad steps around an arc in J1/J2 with J4 drifting: knots crowd the
        // profile's samples and every knot's velocity averages two directions.
        let path: Vec<Joints> = super::super::topp_reference::arc(2000);
        let spline = JointSpline::through(&path, &SPEED);
        let reference = super::super::topp_reference::integrated_time(
            &spline,
            &SPEED,
            &ACCEL,
            super::super::topp_reference::STEPS,
        );
        for limits in [NO_JERK, LIMITS] {
            let w = time_path(&path, &limits);
            assert_executable(&w, &limits);
            let last = w.last().unwrap();
            assert_eq!(last.velocities, [0.0; 6]);
            assert_eq!(last.positions, path[2000]);
            // The arc's turning at full speed needs about 40 rad/s² of J2: without a jerk
            // limit it is timed as fast as the independent reference allows along the
            // same spline, and no faster; with one, within 5 % of that.
            let ratio = last.time_s / reference;
            let most = if limits == NO_JERK { 1.01 } else { 1.05 };
            assert!(
                (0.99..most).contains(&ratio),
                "{} s, reference {reference} s",
                last.time_s
            );
        }
    }
}
