//! A FollowJointTrajectory goal checked by joint_trajectory_controller's rules and turned
//! into the executor's trajectory segments. What the executor checks itself (limits,
//! timing, continuity with the arm, rest at the end) it still decides, on the segments.

use cell_ipc::{GripperCommand, JOINTS, SEGMENT_CAPACITY, TrajectorySegment, Waypoint};

use super::msg::{Goal, INVALID_GOAL, INVALID_JOINTS, JointTrajectoryPoint};

/// Why a goal is refused: its result code and the text for `error_string`.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    pub code: i32,
    pub text: String,
}

fn refuse(code: i32, text: impl Into<String>) -> Refusal {
    Refusal {
        code,
        text: text.into(),
    }
}

/// A goal's motion as the executor takes it.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Every knot, timed from the start of the motion.
    pub waypoints: Vec<Waypoint>,
    /// The knot of each of the goal's points.
    pub point_knots: Vec<usize>,
}

/// The longest goal taken (s) and the most points: bounds on what a goal may ask the face
/// to build, whatever arrives.
pub const MAX_GOAL_S: f64 = 600.0;
pub const MAX_POINTS: usize = 20_000;

/// The largest position (rad) or velocity (rad/s) a goal may state: far beyond any joint's
/// range or speed, so the checks' arithmetic cannot overflow.
pub const MAX_VALUE: f64 = 1000.0;

/// Knots at most this far apart (s): the goal's cubic sampled with its own velocities, the
/// same curve, dense enough for a cancel to find its way to rest a little ahead of the arm.
pub const KNOT_STEP_S: f64 = 0.02;

/// `knots` with knots added between them at most [`KNOT_STEP_S`] apart, on the same cubic;
/// with where each of `knots` is now.
pub fn densified(knots: &[Waypoint]) -> (Vec<Waypoint>, Vec<usize>) {
    let mut out = vec![knots[0]];
    let mut at = vec![0];
    for pair in knots.windows(2) {
        let (t0, t1) = (pair[0].time_from_start_s, pair[1].time_from_start_s);
        let n = ((t1 - t0) / KNOT_STEP_S).ceil().max(1.0) as usize;
        for k in 1..n {
            let t = t0 + (t1 - t0) * k as f64 / n as f64;
            let (q, v, _) = cell_ipc::hermite::sample(pair, t);
            out.push(Waypoint {
                time_from_start_s: t,
                positions_rad: q,
                velocities_rad_s: v,
                ..pair[0]
            });
        }
        out.push(pair[1]);
        at.push(out.len() - 1);
    }
    (out, at)
}

/// For each of the arm's joints (in its order `names`), where the goal's `joint_names` has
/// it: all six, each once, nothing else.
pub fn joint_order(goal_names: &[String], names: &[String]) -> Result<[usize; JOINTS], Refusal> {
    let unknown: Vec<&str> = goal_names
        .iter()
        .filter(|n| !names.contains(n))
        .map(String::as_str)
        .collect();
    let missing: Vec<&str> = names
        .iter()
        .filter(|n| !goal_names.contains(n))
        .map(String::as_str)
        .collect();
    if !unknown.is_empty() || !missing.is_empty() || goal_names.len() != JOINTS {
        return Err(refuse(
            INVALID_JOINTS,
            format!(
                "the goal names joints {goal_names:?}: it must name each of this arm's {} once{}{}",
                names.join(", "),
                if unknown.is_empty() {
                    String::new()
                } else {
                    format!("; unknown here: {}", unknown.join(", "))
                },
                if missing.is_empty() {
                    String::new()
                } else {
                    format!("; missing: {}", missing.join(", "))
                },
            ),
        ));
    }
    let mut order = [0; JOINTS];
    for (j, name) in names.iter().enumerate() {
        order[j] = goal_names
            .iter()
            .position(|n| n == name)
            .expect("checked above");
    }
    Ok(order)
}

/// The goal as knots of the arm's joints (in the order `names`), from `arm_at`, where the
/// arm stands: JTC's rules on the goal, velocities where the goal gives none.
pub fn motion(goal: &Goal, names: &[String], arm_at: &[f64; JOINTS]) -> Result<Motion, Refusal> {
    if !goal.multi_dof_trajectory.joint_names.is_empty()
        || !goal.multi_dof_trajectory.points.is_empty()
    {
        return Err(refuse(
            INVALID_JOINTS,
            "the goal has a multi-DOF trajectory; this arm has only its six revolute joints",
        ));
    }
    let order = joint_order(&goal.trajectory.joint_names, names)?;
    let points = &goal.trajectory.points;
    if points.is_empty() {
        return Err(refuse(INVALID_GOAL, "the goal's trajectory has no points"));
    }
    if points.len() > MAX_POINTS {
        return Err(refuse(
            INVALID_GOAL,
            format!(
                "the goal has {} points; this face takes {MAX_POINTS} at most",
                points.len()
            ),
        ));
    }
    let (mut times, mut positions, mut given) = points_of(points, &order)?;
    if given.iter().any(Option::is_some) && given.iter().any(Option::is_none) {
        return Err(refuse(
            INVALID_GOAL,
            "some points give velocities and some do not: give them for every point or for none",
        ));
    }
    let lead = usize::from(times[0] > 0.0);
    if lead == 1 {
        times.insert(0, 0.0);
        positions.insert(0, *arm_at);
        if given[0].is_some() {
            given.insert(0, Some([0.0; JOINTS]));
        }
    }
    let velocities: Vec<[f64; JOINTS]> = if given[0].is_some() {
        given.into_iter().map(|v| v.expect("all given")).collect()
    } else {
        computed_velocities(&times, &positions)
    };
    let knots: Vec<Waypoint> = (0..times.len())
        .map(|k| Waypoint {
            time_from_start_s: times[k],
            positions_rad: positions[k],
            velocities_rad_s: velocities[k],
            gripper: GripperCommand::Keep.code(),
            _reserved: 0,
            gripper_width_m: 0.0,
        })
        .collect();
    let (waypoints, at) = densified(&knots);
    if waypoints.iter().any(|w| {
        w.positions_rad
            .iter()
            .chain(&w.velocities_rad_s)
            .any(|x| !x.is_finite())
    }) {
        return Err(refuse(
            INVALID_GOAL,
            "the goal's points are so close in time that its velocities overflow",
        ));
    }
    Ok(Motion {
        waypoints,
        point_knots: at[lead..].to_vec(),
    })
}

/// Each point's time, positions and (given) velocities in the arm's joint order.
type Points = (Vec<f64>, Vec<[f64; JOINTS]>, Vec<Option<[f64; JOINTS]>>);

fn points_of(points: &[JointTrajectoryPoint], order: &[usize; JOINTS]) -> Result<Points, Refusal> {
    let mut times = Vec::with_capacity(points.len());
    let mut positions = Vec::with_capacity(points.len());
    let mut given = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let t = p.time_from_start.as_secs_f64();
        if !(0.0..=MAX_GOAL_S).contains(&t) {
            return Err(refuse(
                INVALID_GOAL,
                format!("point {i}: time_from_start {t:.3} s is outside 0 … {MAX_GOAL_S} s"),
            ));
        }
        if i > 0 && t <= times[i - 1] {
            return Err(refuse(
                INVALID_GOAL,
                format!(
                    "point {i}: time_from_start {t:.6} s is not later than point {}'s {:.6} s; times must increase strictly",
                    i - 1,
                    times[i - 1]
                ),
            ));
        }
        let q = ordered(&p.positions, order, i, "positions", true)?;
        let v = ordered(&p.velocities, order, i, "velocities", false)?;
        if !p.accelerations.is_empty() && p.accelerations.len() != JOINTS {
            return Err(refuse(
                INVALID_GOAL,
                format!(
                    "point {i}: {} accelerations for {JOINTS} joints",
                    p.accelerations.len()
                ),
            ));
        }
        times.push(t);
        positions.push(q.expect("positions are required"));
        given.push(v);
    }
    Ok((times, positions, given))
}

/// `values` of point `i` in the arm's joint order; `None` when empty and not `required`.
fn ordered(
    values: &[f64],
    order: &[usize; JOINTS],
    i: usize,
    what: &str,
    required: bool,
) -> Result<Option<[f64; JOINTS]>, Refusal> {
    if values.is_empty() && !required {
        return Ok(None);
    }
    if values.len() != JOINTS {
        return Err(refuse(
            INVALID_GOAL,
            format!("point {i}: {} {what} for {JOINTS} joints", values.len()),
        ));
    }
    if let Some(j) = values
        .iter()
        .position(|v| !(v.is_finite() && v.abs() <= MAX_VALUE))
    {
        return Err(refuse(
            INVALID_GOAL,
            format!(
                "point {i}: {what}[{j}] is {} (no joint goes past ±{MAX_VALUE})",
                values[j]
            ),
        ));
    }
    Ok(Some(std::array::from_fn(|j| values[order[j]])))
}

/// Velocities for knots that have none: at rest at both ends and wherever a joint turns,
/// elsewhere the harmonic mean of the slopes on either side, so the cubic between two
/// knots never overshoots them (Fritsch and Carlson's monotone choice).
pub fn computed_velocities(times: &[f64], positions: &[[f64; JOINTS]]) -> Vec<[f64; JOINTS]> {
    let n = times.len();
    let mut out = vec![[0.0; JOINTS]; n];
    for k in 1..n.saturating_sub(1) {
        for j in 0..JOINTS {
            let before = (positions[k][j] - positions[k - 1][j]) / (times[k] - times[k - 1]);
            let after = (positions[k + 1][j] - positions[k][j]) / (times[k + 1] - times[k]);
            if before * after > 0.0 {
                out[k][j] = 2.0 * before * after / (before + after);
            }
        }
    }
    out
}

/// The motion as segments of plan `plan_id`: at most [`SEGMENT_CAPACITY`] knots each, the
/// next starting at the knot the last ends on, each timed from its own first knot.
pub fn segments(plan_id: u64, waypoints: &[Waypoint]) -> Vec<Box<TrajectorySegment>> {
    cell_ipc::split_into_segments(plan_id, waypoints, |_| Some(SEGMENT_CAPACITY))
}

#[cfg(test)]
mod tests;
