//! Collision-checked joint paths: straight joint moves (with a raised via point when the
//! direct one is blocked) and straight-line Cartesian moves of the flange.

use cell_ipc::GripperCommand;
use nalgebra::{Translation3, Vector3};

use super::moves::{LineFailure, Move, MoveContext, MoveKind, PartState};
use super::timing::{TimedWaypoint, TimingLimits, time_path};
use crate::cell::CellModel;
use crate::collision::SolidShape;
use crate::collision::{CollisionWorld, Hit, Situation};
use crate::kinematics::Joints;

/// Upper bounds on how far any point of the robot, hand or held part can be from each
/// joint axis (m), so a joint step Δq moves nothing more than Σ |Δqᵢ| · rᵢ.
pub const LEVER_ARMS_M: Joints = [1.2, 1.1, 0.75, 0.35, 0.35, 0.25];

/// How far the joints may move a body (m) before its measured reach from the joint axes
/// is measured again during a sweep.
const REACH_STALE_M: f64 = 0.2;

/// How high the via point of a blocked joint move lifts the flange (m).
const VIA_LIFT_M: f64 = 0.15;

/// Largest joint change between two IK points of a straight line before it counts as a
/// jump to another branch (rad).
const MAX_LINE_JUMP_RAD: f64 = 0.2;

/// Builds moves for one plan.
pub struct MoveBuilder<'a> {
    solid: &'a SolidShape,
    cell: &'a CellModel,
    world: &'a CollisionWorld,
    step_m: f64,
}

impl<'a> MoveBuilder<'a> {
    pub fn new(solid: &'a SolidShape, cell: &'a CellModel, world: &'a CollisionWorld) -> Self {
        Self {
            solid,
            cell,
            world,
            step_m: cell.params.collision_step_m,
        }
    }

    /// The cell it builds moves in.
    pub fn cell(&self) -> &'a CellModel {
        self.cell
    }

    /// The same builder checking at a different resolution (tests re-check at 1 mm).
    pub fn with_step(mut self, step_m: f64) -> Self {
        self.step_m = step_m;
        self
    }

    /// The first collision at configuration `q`.
    pub fn check(&self, q: &Joints, context: &MoveContext) -> Option<Hit> {
        self.with_situation(q, context, |robot, situation| {
            self.world.check(robot, situation)
        })
    }

    fn with_situation<T>(
        &self,
        q: &Joints,
        context: &MoveContext,
        f: impl FnOnce(&cell_robot::RobotModel, &Situation) -> T,
    ) -> T {
        let cell = self.cell;
        let links = cell.links_in_world(q);
        let flange = *links.get(cell.robot.flange_link());
        let solid = self.solid;
        let (resting, carried) = match &context.part {
            PartState::Resting(at) => (Some((solid, *at)), None),
            PartState::Carried(in_flange) => (None, Some((solid, flange * in_flange))),
        };
        let situation = Situation {
            links: &links,
            flange,
            opening_m: context.opening_m,
            resting,
            carried,
        };
        f(&cell.robot, &situation)
    }

    /// Clearance (m) at configuration `q`: the smallest distance between things that must
    /// not touch.
    pub fn clearance(&self, q: &Joints, context: &MoveContext) -> f64 {
        self.with_situation(q, context, |robot, situation| {
            self.world.clearance(robot, situation)
        })
    }

    /// The first collision on the straight joint segment a → b, end included, start not.
    pub fn check_segment(&self, a: &Joints, b: &Joints, context: &MoveContext) -> Option<Hit> {
        self.check_path(&[*a, *b], context)
    }

    /// The first collision along the joint polyline `path`, its end included, its start
    /// not: conservative advancement pair by pair.
    ///
    /// Two bodies move relative to one another only through the joints one follows and
    /// the other does not, and no point of the moving one travels more than Σ |Δqᵢ| · rᵢ
    /// over those joints, rᵢ its reach from axis i. So a pair measured d apart is clear
    /// until that sum reaches max(d, collision step), and is measured again only then: a
    /// pair far apart is measured once per move, the nearest one every step. Like
    /// stepping every pair by the smallest clearance
    /// ([`MoveBuilder::check_segment_every_pair`]) it cannot jump over an obstacle thicker
    /// than the collision step.
    pub fn check_path(&self, path: &[Joints], context: &MoveContext) -> Option<Hit> {
        let (first, last) = (path.first()?, path.last()?);
        let (joints, mut granted, mut reach) =
            self.with_situation(first, context, |robot, situation| {
                let joints = self.world.pair_joints(robot, situation);
                let mut d = vec![0.0; joints.len()];
                let mut reach = vec![[0.0; 6]; joints.len()];
                let axes = robot.joint_axes(situation.links);
                self.world.pair_clearances(
                    robot,
                    situation,
                    &|_| true,
                    &mut d,
                    Some((&axes, &mut reach)),
                );
                (joints, d, reach)
            });
        let step = self.step_m;
        // (The start is not checked: a pair touching there is allowed one step.)
        for g in &mut granted {
            *g = g.max(step);
        }
        let mut left = granted.clone();
        let mut rates = vec![0.0; joints.len()];
        let mut fresh = vec![0.0; joints.len()];
        let mut due = vec![false; joints.len()];
        // Joint travel since `reach` was measured.
        let mut since = [0.0f64; 6];
        for w in path.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            let span: Joints = std::array::from_fn(|i| (b[i] - a[i]).abs());
            let mut u = 0.0;
            loop {
                // Each body's reach from an axis grows at most by what the joints after
                // that axis move it, up to this segment's end.
                let growth: Joints =
                    std::array::from_fn(|j| (since[j] + span[j] * (1.0 - u)) * LEVER_ARMS_M[j]);
                for ((rate, moving), reach) in rates.iter_mut().zip(&joints).zip(&reach) {
                    let mut after = 0.0;
                    *rate = 0.0;
                    for i in (0..6).rev().filter(|&i| moving[i]) {
                        *rate += span[i] * (reach[i] + after).min(LEVER_ARMS_M[i]);
                        after += growth[i];
                    }
                }
                // The largest advance every pair's remaining clearance allows.
                let advance = left
                    .iter()
                    .zip(&rates)
                    .filter(|(_, r)| **r > 0.0)
                    .map(|(l, r)| l / r)
                    .fold(f64::INFINITY, f64::min)
                    .min(1.0 - u);
                for (l, r) in left.iter_mut().zip(&rates) {
                    *l -= r * advance;
                }
                for (s, d) in since.iter_mut().zip(&span) {
                    *s += d * advance;
                }
                u += advance;
                if u >= 1.0 {
                    break;
                }
                // Measured again: the pairs that ran out, and with them those within a
                // quarter of running out (one configuration serves them all).
                for (d, (l, g)) in due.iter_mut().zip(left.iter().zip(&granted)) {
                    *d = *l <= 0.25 * g;
                }
                let q: Joints = std::array::from_fn(|i| a[i] + u * (b[i] - a[i]));
                // Reaches are measured again once the joints have moved the bodies far
                // enough to loosen them.
                let stale = (0..6).map(|j| since[j] * LEVER_ARMS_M[j]).sum::<f64>() > REACH_STALE_M;
                let touching = self.with_situation(&q, context, |robot, situation| {
                    let axes = stale.then(|| robot.joint_axes(situation.links));
                    let reach = axes.as_ref().map(|axes| (axes, reach.as_mut_slice()));
                    self.world
                        .pair_clearances(robot, situation, &|p| due[p], &mut fresh, reach)
                });
                if stale {
                    since = [0.0; 6];
                }
                if touching {
                    return self.check(&q, context).or(Some(Hit::Touching));
                }
                for p in 0..joints.len() {
                    if due[p] {
                        granted[p] = fresh[p].max(step);
                        left[p] = granted[p];
                    }
                }
            }
        }
        // The end exactly, as every pair there.
        if self.clearance(last, context) <= 0.0 {
            return self.check(last, context).or(Some(Hit::Touching));
        }
        None
    }

    /// The first collision on the segment a → b, stepping every pair by the smallest
    /// clearance of all (at least the collision step) with no point moving more than
    /// Σ |Δqᵢ| · rᵢ over all joints: the reference [`MoveBuilder::check_path`] is tested
    /// against.
    pub fn check_segment_every_pair(
        &self,
        a: &Joints,
        b: &Joints,
        context: &MoveContext,
    ) -> Option<Hit> {
        let sweep: f64 = (0..6).map(|i| (b[i] - a[i]).abs() * LEVER_ARMS_M[i]).sum();
        let at = |u: f64| -> Joints { std::array::from_fn(|i| a[i] + u * (b[i] - a[i])) };
        if sweep <= 0.0 {
            return self.check(b, context);
        }
        let mut u = 0.0;
        let mut clearance = self.clearance(a, context);
        loop {
            u = (u + clearance.max(self.step_m) / sweep).min(1.0);
            let q = at(u);
            clearance = self.clearance(&q, context);
            if clearance <= 0.0 {
                return self.check(&q, context).or(Some(Hit::Touching));
            }
            if u >= 1.0 {
                return None;
            }
        }
    }

    /// A collision-free joint path from `from` to `to`: direct, or up–across–down through
    /// via points raised above both ends, its corners blended where the blend is clear.
    pub fn joint_move(
        &self,
        from: &Joints,
        to: &Joints,
        context: &MoveContext,
    ) -> Result<Vec<Joints>, Hit> {
        let Some(hit) = self.check_segment(from, to, context) else {
            return Ok(vec![*from, *to]);
        };
        let raise = |q: &Joints| {
            let flange = self.cell.robot.flange(q);
            let up = Translation3::from(Vector3::z() * VIA_LIFT_M) * flange;
            self.cell.kinematics.nearest(&up, q)
        };
        let (Some(up_from), Some(up_to)) = (raise(from), raise(to)) else {
            return Err(hit);
        };
        let path = vec![*from, up_from, up_to, *to];
        if path
            .windows(2)
            .all(|w| self.check_segment(&w[0], &w[1], context).is_none())
        {
            Ok(self.blended(path, context))
        } else {
            Err(hit)
        }
    }

    /// The clear `path` with its corners cut within the blend tolerance: both, or the one
    /// whose blend is clear, or neither.
    fn blended(&self, path: Vec<Joints>, context: &MoveContext) -> Vec<Joints> {
        let tolerance = self.cell.params.blend_tolerance_rad;
        if tolerance <= 0.0 || path.len() < 3 {
            return path;
        }
        let inner = |k: usize| k > 0 && k + 1 < path.len();
        let all: Vec<bool> = (0..path.len()).map(inner).collect();
        let each = (1..path.len() - 1).map(|c| (0..path.len()).map(|k| k == c).collect());
        for round in std::iter::once(all).chain(each) {
            let candidate = super::blend::rounded(&path, &round, tolerance);
            if self.check_path(&candidate, context).is_none() {
                return candidate;
            }
        }
        path
    }

    /// The way out for a hand left next to the part (a task aborted on its way in or out):
    /// straight back along the hand's own approach axis by the approach distance, checked.
    pub fn back_off(
        &self,
        from: &Joints,
        context: &MoveContext,
    ) -> Result<Vec<Joints>, LineFailure> {
        let flange = self.cell.robot.flange(from);
        let back =
            flange * Translation3::from(-Vector3::z() * self.cell.params.approach_distance_m);
        let to = self
            .cell
            .kinematics
            .nearest(&back, from)
            .ok_or(LineFailure::Unreachable)?;
        self.straight(from, &to, context)
    }

    /// IK points along the flange's straight line from FK(`from`) to FK(`to`), `step_m`
    /// apart, staying on one IK branch; no collision checks.
    pub fn straight_ik(
        &self,
        from: &Joints,
        to: &Joints,
        step_m: f64,
    ) -> Result<Vec<Joints>, LineFailure> {
        let robot = &self.cell.robot;
        let (a, b) = (robot.flange(from), robot.flange(to));
        let distance = (b.translation.vector - a.translation.vector).norm();
        let steps = ((distance / step_m).ceil() as usize).max(1);
        let mut path = vec![*from];
        for k in 1..=steps {
            let previous = *path.last().unwrap_or(from);
            let q = if k == steps {
                *to
            } else {
                let pose = a.lerp_slerp(&b, k as f64 / steps as f64);
                self.cell
                    .kinematics
                    .nearest(&pose, &previous)
                    .ok_or(LineFailure::Unreachable)?
            };
            let jump = (0..6)
                .map(|i| (q[i] - previous[i]).abs())
                .fold(0.0, f64::max);
            if jump > MAX_LINE_JUMP_RAD * step_m / self.cell.params.collision_step_m.max(1e-6) {
                return Err(LineFailure::Discontinuous);
            }
            path.push(q);
        }
        Ok(path)
    }

    /// The flange moving in a straight line from FK(`from`) to FK(`to`), as IK points no
    /// more than one collision step apart, the polyline through them checked.
    pub fn straight(
        &self,
        from: &Joints,
        to: &Joints,
        context: &MoveContext,
    ) -> Result<Vec<Joints>, LineFailure> {
        let path = self.straight_ik(from, to, self.step_m)?;
        match self.check_path(&path, context) {
            Some(hit) => Err(LineFailure::Blocked(hit)),
            None => Ok(path),
        }
    }

    /// Times a path; the first waypoint carries `gripper`, if any.
    pub fn timed(
        &self,
        kind: MoveKind,
        transfer: usize,
        path: Vec<Joints>,
        context: MoveContext,
        gripper: Option<(GripperCommand, f64)>,
    ) -> Move {
        let robot = &self.cell.robot;
        let limits = TimingLimits {
            speed_rad_s: robot.velocity_limits(),
            accel_rad_s2: self.cell.params.acceleration_limits_rad_s2,
            jerk_rad_s3: self.cell.params.jerk_limits_rad_s3,
            min_interval_s: self.cell.params.min_waypoint_interval_s,
        };
        let mut waypoints = time_path(&path, &limits);
        if let (Some((command, width)), Some(first)) = (gripper, waypoints.first_mut()) {
            first.gripper = command;
            first.gripper_width_m = width;
        }
        Move {
            kind,
            transfer,
            path,
            context,
            waypoints,
        }
    }

    /// Standing still at `q` while the jaws travel `travel_m` to `width_m`.
    #[allow(clippy::too_many_arguments)]
    pub fn dwell(
        &self,
        kind: MoveKind,
        transfer: usize,
        q: &Joints,
        context: MoveContext,
        command: GripperCommand,
        width_m: f64,
        travel_m: f64,
    ) -> Move {
        // Jaw travel at its speed, plus settling time for the grip.
        let duration = travel_m.abs() / self.cell.gripper.config.jaw_speed_m_s + 0.2;
        let still = |t: f64, gripper| TimedWaypoint {
            time_s: t,
            positions: *q,
            velocities: [0.0; 6],
            gripper,
            gripper_width_m: width_m,
        };
        Move {
            kind,
            transfer,
            path: vec![*q],
            context,
            waypoints: vec![still(0.0, command), still(duration, GripperCommand::Keep)],
        }
    }
}
