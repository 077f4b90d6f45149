//! Ending a running plan on its own path with the executor's trajectory replacement
//! rather than a stop: a cancelled task, or one whose rest cannot be planned, gives way a
//! little ahead of the arm to a motion that follows the same path while its clock slows
//! to a standstill (σ(τ) = t₀ + τ − τ²/2T), within every joint's limits as the executor
//! interpolates it. The executor then completes that plan and stands idle: no stop to
//! lift, no reset. Where it cannot be (too little motion streamed, the arm held or
//! slowing already), the caller stops the arm instead. [`replacement`] is what
//! [`super::arm`] calls: the running plan's rest as a plan of the cell's own.

use cell_ipc::hermite::HermiteCubic;
use cell_ipc::{
    ExecutorMode, JointState, SEGMENT_CAPACITY, SEGMENT_REPLACES_FLAG, TrajectorySegment, Waypoint,
};

use super::execution::{Execution, own_plan_payload};
use crate::cell::CellModel;
use crate::kinematics::Joints;
use crate::motion::timing::TimingLimits;

/// How far ahead of the arm's newest known waypoint the replacement takes over (s on the
/// plan's clock): the planner's loop and the IPC to the executor fit in it.
pub const LEAD_S: f64 = 0.06;

/// Limits the slow-down keeps to, as a share of the cell's (the executor allows none over).
const MARGIN: f64 = 0.9;

/// A replacement that brings the running plan to rest on its path.
#[derive(Debug)]
pub struct RestOnPath {
    pub segment: Box<TrajectorySegment>,
    /// Where it takes over, on the old plan's clock (s) ...
    pub at_s: f64,
    /// ... and how long it takes from there to stand (s).
    pub stops_in_s: f64,
}

/// The running plan `old` (its segments from the first, `streamed` of them accepted by the
/// executor) replaced from a little ahead of where `state` shows the arm by plan
/// `plan_id`, which slows along the same path to rest. `Err` says why none fits.
pub fn rest_on_path(
    old: &[Box<TrajectorySegment>],
    streamed: usize,
    state: &JointState,
    limits: &TimingLimits,
    plan_id: u64,
) -> Result<RestOnPath, String> {
    let Some(first) = old.first() else {
        return Err("the plan has no motion".into());
    };
    if state.active_plan_id != first.plan_id {
        return Err(format!(
            "the executor is not running the plan yet (it runs plan {})",
            state.active_plan_id
        ));
    }
    if ExecutorMode::try_from(state.mode).ok() != Some(ExecutorMode::Executing)
        || state.time_scale <= 0.0
    {
        return Err("the arm is held or already stopping".into());
    }
    let path = PlanPath::new(old);
    let segment = state.active_segment as usize;
    let Some(active) = old.get(segment) else {
        return Err(format!("the executor runs segment {segment}, unknown here"));
    };
    let w = active.waypoints();
    let next = (state.active_waypoint as usize + 1).min(w.len().saturating_sub(1));
    let at_s = path.starts[segment] + w.get(next).map_or(0.0, |k| k.time_from_start_s) + LEAD_S;
    let known_s = path.starts[streamed.min(old.len())];
    if at_s >= known_s {
        return Err(format!(
            "the arm is within {:.0} ms of the end of the motion streamed to it",
            (known_s - at_s + LEAD_S).max(0.0) * 1e3
        ));
    }
    let (bound_s, bound_at_rest) = path.next_rest(at_s);
    let mut horizon = 0.04;
    while horizon <= 8.0 {
        if let Some(waypoints) = slow_down(&path, at_s, horizon, bound_s, bound_at_rest, limits) {
            let mut segment = Box::new(TrajectorySegment {
                plan_id,
                segment_index: 0,
                segment_count: 1,
                flags: SEGMENT_REPLACES_FLAG,
                replaces_plan_id: first.plan_id,
                replace_at_s: at_s,
                ..TrajectorySegment::default()
            });
            let stops_in_s = waypoints.last().map_or(0.0, |w| w.time_from_start_s);
            segment.waypoint_count = waypoints.len() as u32;
            segment.waypoints[..waypoints.len()].copy_from_slice(&waypoints);
            return Ok(RestOnPath {
                segment,
                at_s,
                stops_in_s,
            });
        }
        horizon *= 1.25;
    }
    Err("no slow-down along the path keeps within the joints' limits".into())
}

/// The waypoints of the slow-down with clock horizon `horizon` (the clock stops after
/// `horizon` s, having run `horizon`/2 of the path), or `None` when it breaks a limit or
/// runs past `bound_s` where the path does not rest.
fn slow_down(
    path: &PlanPath,
    at_s: f64,
    horizon: f64,
    bound_s: f64,
    bound_at_rest: bool,
    limits: &TimingLimits,
) -> Option<Vec<Waypoint>> {
    let clock = |tau: f64| at_s + tau - tau * tau / (2.0 * horizon);
    // Where the clock would pass the bound: the path stands there (or may not be passed).
    let reach = bound_s - at_s;
    let step = (2.0 * limits.min_interval_s * 1.01).max(0.008);
    let end = if reach < horizon / 2.0 {
        if !bound_at_rest {
            return None;
        }
        // (At least a step: past the bound the arm stands there, so a rest that comes
        // within a tick still makes a segment the executor takes.)
        (horizon * (1.0 - (1.0 - 2.0 * reach / horizon).max(0.0).sqrt())).max(step)
    } else {
        horizon
    };
    let n = ((end / step).ceil() as usize).clamp(1, SEGMENT_CAPACITY - 1);
    let mut waypoints: Vec<Waypoint> = (0..=n)
        .map(|k| {
            let tau = end * k as f64 / n as f64;
            let t = clock(tau).min(bound_s);
            let (q, qd) = path.sample(t);
            let rate = 1.0 - tau / horizon;
            Waypoint {
                time_from_start_s: tau,
                positions_rad: q,
                velocities_rad_s: qd.map(|v| v * rate),
                ..Waypoint::default()
            }
        })
        .collect();
    if let Some(last) = waypoints.last_mut() {
        last.velocities_rad_s = [0.0; 6];
    }
    let fits = waypoints.windows(2).all(|pair| {
        let gap = pair[1].time_from_start_s - pair[0].time_from_start_s;
        gap >= limits.min_interval_s
            && (0..6).all(|j| {
                let cubic = HermiteCubic::new(&pair[0], &pair[1], j);
                let accel = cubic.end_accelerations().map(f64::abs);
                let speed = cubic
                    .speed_peak_time()
                    .map_or(0.0, |tau| cubic.velocity(tau).abs())
                    .max(pair[0].velocities_rad_s[j].abs());
                accel[0].max(accel[1]) <= limits.accel_rad_s2[j] * MARGIN
                    && 6.0 * cubic.c3.abs() <= limits.jerk_rad_s3[j] * MARGIN
                    && speed <= limits.speed_rad_s[j]
            })
    });
    fits.then_some(waypoints)
}

/// A plan's segments as one motion on its clock, sampled as the executor does.
struct PlanPath<'a> {
    segments: &'a [Box<TrajectorySegment>],
    /// Each segment's start on the plan's clock, and the end of the last.
    starts: Vec<f64>,
}

impl<'a> PlanPath<'a> {
    fn new(segments: &'a [Box<TrajectorySegment>]) -> Self {
        let mut starts = vec![0.0];
        for s in segments {
            let end = s.waypoints().last().map_or(0.0, |w| w.time_from_start_s);
            starts.push(starts[starts.len() - 1] + end);
        }
        Self { segments, starts }
    }

    /// Position and velocity at `t` on the plan's clock (held at the ends).
    fn sample(&self, t: f64) -> (Joints, Joints) {
        let i = self.starts[1..]
            .iter()
            .position(|&end| t <= end)
            .unwrap_or(self.segments.len().saturating_sub(1));
        let w = self.segments[i].waypoints();
        if w.is_empty() {
            return ([0.0; 6], [0.0; 6]);
        }
        // As the executor samples it (one definition of the cubic between the knots).
        let (q, qd, _) = cell_ipc::hermite::sample(w, t - self.starts[i]);
        (q, qd)
    }

    /// The first waypoint at or after `t` where the arm stands (every velocity 0), and
    /// true; or the end of the known motion, and whether it stands there.
    fn next_rest(&self, t: f64) -> (f64, bool) {
        for (i, s) in self.segments.iter().enumerate() {
            for w in s.waypoints() {
                let at = self.starts[i] + w.time_from_start_s;
                if at >= t && w.velocities_rad_s.iter().all(|v| *v == 0.0) {
                    return (at, true);
                }
            }
        }
        let end = self.starts[self.starts.len() - 1];
        (end, false)
    }
}

/// The running plan `exe` of arm `arm` brought to rest on its path ([`rest_on_path`]) as
/// a plan of the cell's own to install once `exe` is done with, with the note that says
/// where it takes over; `Err` says why none fits (the caller stops the arm instead).
pub fn replacement(
    exe: &Execution,
    state: Option<JointState>,
    cell: &CellModel,
    arm: &str,
) -> Result<(Execution, String), String> {
    let state = state.ok_or_else(|| "no state".to_string())?;
    let id = cell_ipc::RECOVERY_PLAN_IDS | cell_ipc::REST_PLAN_IDS | state.tick;
    let limits = TimingLimits {
        speed_rad_s: cell.robot.velocity_limits(),
        accel_rad_s2: cell.params.acceleration_limits_rad_s2,
        jerk_rad_s3: cell.params.jerk_limits_rad_s3,
        min_interval_s: cell.params.min_waypoint_interval_s,
    };
    let rest = rest_on_path(&exe.segments, exe.streamed(), &state, &limits, id)?;
    let text = format!(
        "its plan gives way {:.2} s into its motion to a slow-down along its path, standing {:.0} ms later",
        rest.at_s,
        rest.stops_in_s * 1e3
    );
    let payload = own_plan_payload(id, arm, &state);
    let mut own = Execution::new(None, payload, vec![rest.segment], Some(state));
    own.rest_of = Some(exe.payload.request_id);
    Ok((own, text))
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: TimingLimits = TimingLimits {
        speed_rad_s: [2.0; 6],
        accel_rad_s2: [7.0; 6],
        jerk_rad_s3: [350.0; 6],
        min_interval_s: 0.002,
    };

    /// J1 from 0 to `delta` over `duration` s, rest to rest (cosine), J2 on the curve
    /// q2 = q1²/2 (a path that is one in two joints), in `parts` segments of plan 7.
    fn plan(delta: f64, duration: f64, parts: usize) -> Vec<Box<TrajectorySegment>> {
        let per = 40;
        let knot = |global: usize, t0: f64| {
            let u = global as f64 / (per * parts) as f64;
            let q = delta * (1.0 - (std::f64::consts::PI * u).cos()) / 2.0;
            let qd =
                delta * std::f64::consts::PI * (std::f64::consts::PI * u).sin() / (2.0 * duration);
            let mut w = Waypoint {
                time_from_start_s: u * duration - t0,
                ..Waypoint::default()
            };
            (w.positions_rad[0], w.velocities_rad_s[0]) = (q, qd);
            (w.positions_rad[1], w.velocities_rad_s[1]) = (0.5 * q * q, q * qd);
            w
        };
        (0..parts)
            .map(|p| {
                let t0 = (p * per) as f64 / (per * parts) as f64 * duration;
                let mut s = Box::new(TrajectorySegment {
                    plan_id: 7,
                    segment_index: p as u32,
                    segment_count: parts as u32,
                    waypoint_count: per as u32 + 1,
                    ..TrajectorySegment::default()
                });
                for k in 0..=per {
                    s.waypoints[k] = knot(p * per + k, t0);
                }
                s
            })
            .collect()
    }

    fn running(segment: u32, waypoint: u32) -> JointState {
        JointState {
            mode: ExecutorMode::Executing.code(),
            active_plan_id: 7,
            active_segment: segment,
            active_waypoint: waypoint,
            time_scale: 1.0,
            ..JointState::default()
        }
    }

    #[test]
    fn the_rest_starts_on_the_running_path_and_stands_within_the_limits() {
        let old = plan(1.5, 2.0, 3);
        let path = PlanPath::new(&old);
        // Mid-way through the second segment: the arm at full speed.
        let rest = rest_on_path(&old, 3, &running(1, 20), &LIMITS, 99).unwrap();
        let s = &rest.segment;
        assert_eq!(
            (s.plan_id, s.flags, s.replaces_plan_id),
            (99, SEGMENT_REPLACES_FLAG, 7)
        );
        assert_eq!(rest.at_s, s.replace_at_s);
        let w = s.waypoints();
        // Where and how fast the old motion is at the switch, as the executor samples it.
        let (q, qd) = path.sample(rest.at_s);
        assert_eq!(w[0].positions_rad, q);
        assert_eq!(w[0].velocities_rad_s, qd);
        assert!(qd[0] > 1.0, "{qd:?}");
        // Forward along the old path only, to rest.
        for pair in w.windows(2) {
            assert!(pair[1].positions_rad[0] >= pair[0].positions_rad[0]);
            let cubic = HermiteCubic::new(&pair[0], &pair[1], 0);
            for a in cubic.end_accelerations() {
                assert!(a.abs() <= 7.0 * MARGIN + 1e-9, "{a}");
            }
        }
        let last = w[w.len() - 1];
        assert_eq!(last.velocities_rad_s, [0.0; 6]);
        assert!(last.positions_rad[0] < 1.5, "it ran to the plan's end");
        // On the old path (q2 = q1²/2) at the knots and between them, as the executor
        // interpolates.
        for pair in w.windows(2) {
            let h = pair[1].time_from_start_s - pair[0].time_from_start_s;
            let [c1, c2] = [0, 1].map(|j| HermiteCubic::new(&pair[0], &pair[1], j));
            for tau in [0.0, 0.5 * h, h] {
                let (q1, q2) = (c1.position(tau), c2.position(tau));
                assert!((q2 - 0.5 * q1 * q1).abs() < 1e-5, "{q1} {q2}");
            }
        }
        assert!(rest.stops_in_s > 0.0 && rest.stops_in_s < 2.0);
    }

    #[test]
    fn it_never_runs_past_the_plans_own_rest() {
        let old = plan(1.5, 2.0, 3);
        // Close to the end, slow already: it stands at or before the plan's end.
        let rest = rest_on_path(&old, 3, &running(2, 30), &LIMITS, 99).unwrap();
        let w = rest.segment.waypoints();
        let last = w[w.len() - 1];
        assert!(last.positions_rad[0] <= 1.5 + 1e-12, "{last:?}");
        assert!(last.positions_rad[0] >= w[0].positions_rad[0]);
        assert_eq!(last.velocities_rad_s, [0.0; 6]);
        // A slow-down longer than the path to a rest point ends on that point; one
        // that would run past the end of what is known, not at rest, is none.
        let path = PlanPath::new(&old);
        let (at, bound) = (1.0, 1.05);
        let w = slow_down(
            &path,
            at,
            4.0,
            bound,
            true,
            &TimingLimits {
                accel_rad_s2: [1e3; 6],
                jerk_rad_s3: [1e9; 6],
                ..LIMITS
            },
        )
        .unwrap();
        let last = w[w.len() - 1];
        assert!((last.positions_rad[0] - path.sample(bound).0[0]).abs() < 1e-12);
        assert_eq!(last.velocities_rad_s, [0.0; 6]);
        assert!(slow_down(&path, at, 4.0, bound, false, &LIMITS).is_none());
        // Taking over where the plan stands already (its end): a segment that stands.
        let w = slow_down(&path, 2.0, 0.04, 2.0, true, &LIMITS).unwrap();
        assert!(w.len() >= 2 && w[w.len() - 1].time_from_start_s >= LIMITS.min_interval_s);
        assert!(w.iter().all(|k| (k.positions_rad[0] - 1.5).abs() < 1e-12));
    }

    #[test]
    fn it_declines_where_it_cannot_take_over() {
        let old = plan(1.5, 2.0, 3);
        // Only the first segment streamed, the arm at its end.
        let why = rest_on_path(&old, 1, &running(0, 39), &LIMITS, 99).unwrap_err();
        assert!(why.contains("end of the motion streamed"), "{why}");
        let why = rest_on_path(&old, 3, &running(0, 5), &LIMITS, 99)
            .map(|_| ())
            .and_then(|()| {
                let mut held = running(0, 5);
                held.time_scale = 0.0;
                rest_on_path(&old, 3, &held, &LIMITS, 99).map(|_| ())
            })
            .unwrap_err();
        assert!(why.contains("held"), "{why}");
        let mut other = running(0, 5);
        other.active_plan_id = 3;
        let why = rest_on_path(&old, 3, &other, &LIMITS, 99).unwrap_err();
        assert!(why.contains("not running the plan"), "{why}");
    }
}
