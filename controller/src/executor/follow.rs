//! One control period of the executor: follow the active segment on its clock, hand over
//! at segment boundaries, apply gripper commands as their waypoints pass, watch the
//! measurement, the path tolerance and the stream, and stop along the path when told to.

use cell_ipc::{
    ExecutorMode, FailureReason, GripperCommand, SEGMENT_SETS_PART_POSE_FLAG, TrajectorySegment,
};

use cell_sim::{PartName, PartPlacement};

use super::health::{gripper_not_ready, not_ready};
use super::{Active, Executor, PATH_LOOKAHEAD_TICKS, PATH_WINDOW_TICKS, Pause, ramp};
use crate::driver::{DriverCommand, DriverState, GripperHealth, GripperTarget, Joints};
use crate::trajectory::sample;

impl Executor {
    /// One control period of `dt_s`: returns the command to send.
    pub fn tick(&mut self, dt_s: f64, measured: &DriverState) -> DriverCommand {
        self.part_attached = measured.part_attached;
        self.part_rest_s = measured.part_rest_s;
        self.gripper_activating = measured.gripper == GripperHealth::Activating;
        self.settle(dt_s, measured);
        let finite = measured
            .positions_rad
            .iter()
            .chain(&measured.velocities_rad_s)
            .all(|v| v.is_finite());
        if !finite {
            if self.mode != ExecutorMode::Fault {
                self.fault(FailureReason::InvalidMeasurement, None);
            }
        } else if measured.hand_collisions != self.hand_collisions {
            // The hand ran into the part: the driver stopped it there; stop the arm with it.
            self.hand_collisions = measured.hand_collisions;
            if self.mode != ExecutorMode::Fault {
                self.fault(FailureReason::HandCollision, Some(measured.positions_rad));
            }
        } else if let Some(why) = not_ready(measured.health) {
            // The robot cannot follow: hold the last command (a robot that went silent may
            // still hear it) until it reports itself again, then where it is.
            if self.mode != ExecutorMode::Fault {
                self.fault(why, None);
                self.hold_on_robot = true;
            }
        } else if let Some(why) = gripper_not_ready(measured.gripper) {
            // The jaws cannot be trusted: the arm stops where it is until a reset.
            if self.mode != ExecutorMode::Fault {
                self.fault(why, Some(measured.positions_rad));
            }
        } else if measured.fresh {
            // Path tolerance: the measurement against the path commanded over the last few
            // ticks and carried on a few ahead along the commanded velocity, so a robot
            // whose feedback comes a few milliseconds early or late (EGM over a network)
            // is on its path; one that stops or strays is not.
            let newest = self.recent[self.recent_head];
            let velocity = self.command.velocities_rad_s;
            let ahead = (1..=PATH_LOOKAHEAD_TICKS).map(|k| -> Joints {
                std::array::from_fn(|j| newest[j] + velocity[j] * dt_s * k as f64)
            });
            // Each candidate's worst joint, as a share of its tolerance; the best candidate
            // is how far off the path the arm is.
            let tolerance = &self.settings.path_tolerance_rad;
            let (share, joint, error) = self
                .recent
                .iter()
                .copied()
                .chain(ahead)
                .map(|c| {
                    (0..6)
                        .map(|j| {
                            let error = (measured.positions_rad[j] - c[j]).abs();
                            (error / tolerance[j], j, error)
                        })
                        .fold(
                            (0.0, 0, 0.0),
                            |worst, this| {
                                if this.0 > worst.0 { this } else { worst }
                            },
                        )
                })
                .fold((f64::INFINITY, 0, 0.0), |best, this| {
                    if this.0 < best.0 { this } else { best }
                });
            if share > 1.0 && self.mode != ExecutorMode::Fault {
                self.fault(FailureReason::PathTolerance, Some(measured.positions_rad));
                self.abort_joint = joint as u32 + 1;
                self.abort_error = error;
            }
        }
        match self.mode {
            ExecutorMode::Fault => {
                self.command.velocities_rad_s = [0.0; 6];
                // The robot's own fault: it stands where it reports itself (restarted,
                // or stopped short of the commands it did not hear). Holding the last
                // command instead would drive it there, unplanned, as soon as it listens.
                if self.hold_on_robot && measured.fresh && finite {
                    self.command.positions_rad = measured.positions_rad;
                }
            }
            ExecutorMode::Holding => {
                self.command.velocities_rad_s = [0.0; 6];
                if self.pause == Pause::Underrun {
                    self.wait_for_segment(dt_s);
                }
            }
            ExecutorMode::Idle | ExecutorMode::Executing | ExecutorMode::Stopping => {
                self.follow(dt_s)
            }
        }
        self.recent_head = (self.recent_head + 1) % PATH_WINDOW_TICKS;
        self.recent[self.recent_head] = self.command.positions_rad;
        self.command
    }

    /// Drops everything and holds: at `hold_at` (the measured position), or at the last
    /// command when the measurement cannot be trusted.
    pub(super) fn fault(&mut self, reason: FailureReason, hold_at: Option<Joints>) {
        self.drop_all(reason);
        self.hold_on_robot = false;
        self.last_abort = reason;
        if let Some(q) = hold_at {
            self.command.positions_rad = q;
        }
        self.command.velocities_rad_s = [0.0; 6];
        self.pause = Pause::None;
        self.mode = ExecutorMode::Fault;
    }

    /// A plan whose motion ended: done once the arm has arrived at its last waypoint and
    /// its part rests; aborted when the arm has not arrived within the goal time.
    fn settle(&mut self, dt_s: f64, measured: &DriverState) {
        let Some(settling) = self.settling.as_mut() else {
            return;
        };
        settling.waited_s += dt_s;
        let goal = &self.settings.goal;
        let off = |j: usize| (measured.positions_rad[j] - settling.goal[j]).abs();
        if !settling.arrived {
            settling.arrived = measured.converged != Some(false)
                && (0..6).all(|j| {
                    off(j) <= goal.position_rad[j]
                        && measured.velocities_rad_s[j].abs() <= goal.velocity_rad_s[j]
                });
        }
        let (plan, waited_s, arrived) = (settling.plan, settling.waited_s, settling.arrived);
        if arrived
            && (self.part_rest_s >= self.settings.rest_time_s
                || waited_s >= self.settings.settle_timeout_s)
        {
            self.complete(plan);
        } else if !arrived && waited_s >= goal.time_s {
            // The joint furthest out of its tolerances, by share of them.
            let share = |j: usize| {
                (off(j) / goal.position_rad[j])
                    .max(measured.velocities_rad_s[j].abs() / goal.velocity_rad_s[j])
            };
            let joint = (0..6)
                .max_by(|a, b| share(*a).total_cmp(&share(*b)))
                .unwrap_or(0);
            let error = off(joint);
            self.drop_all(FailureReason::GoalToleranceViolated);
            self.abort_joint = joint as u32 + 1;
            self.abort_error = error;
            if self.mode == ExecutorMode::Executing {
                self.mode = ExecutorMode::Idle;
            }
        }
    }

    pub(super) fn wait_for_segment(&mut self, dt_s: f64) {
        self.underrun_waited_s += dt_s;
        if self.underrun_waited_s >= self.settings.underrun_timeout_s {
            self.drop_all(FailureReason::Underrun);
            self.pause = Pause::None;
            self.time_scale = self.speed;
            self.target_scale = self.speed;
            self.mode = ExecutorMode::Idle;
        }
    }

    pub(super) fn follow(&mut self, dt_s: f64) {
        if self.active.is_none() && !self.start_next(dt_s) {
            return;
        }
        // The trajectory clock's rate moves towards its target as fast as every joint's
        // acceleration limit allows (time scaling).
        if let (Some(path), Some(active)) = (self.path(), self.active.as_ref()) {
            self.time_scale = ramp::next_rate(
                path,
                active.t,
                self.time_scale,
                self.target_scale,
                &self.command.velocities_rad_s,
                &self.settings.ramp_acceleration_rad_s2,
                dt_s,
            );
        }
        let Some(active) = self.active.as_mut() else {
            return;
        };
        active.t += dt_s * self.time_scale;
        self.apply_gripper();
        self.hand_over();
        let Some(active) = self.active.as_mut() else {
            return;
        };
        let (q, qd, k) = sample(active.segment.waypoints(), active.t);
        active.waypoint = k;
        self.command.positions_rad = q;
        self.command.velocities_rad_s = qd.map(|v| v * self.time_scale);
        self.watch_underrun(dt_s);
        if self.time_scale == 0.0 && self.target_scale == 0.0 && self.pause != Pause::None {
            self.clock_stopped();
        }
    }

    /// Starts the next queued segment from rest; false when there is nothing to follow.
    pub(super) fn start_next(&mut self, dt_s: f64) -> bool {
        if self.braking(dt_s) {
            return false;
        }
        if self.settling.is_some() {
            // The plan's part is still moving: the arm stands at the plan's end.
            self.command.velocities_rad_s = [0.0; 6];
            return false;
        }
        if self.gripper_activating {
            // Queued segments wait for the gripper.
            self.command.velocities_rad_s = [0.0; 6];
            return false;
        }
        if self.pause == Pause::Operator || self.queue.is_empty() {
            self.command.velocities_rad_s = [0.0; 6];
            self.mode = if self.pause == Pause::Operator {
                ExecutorMode::Holding
            } else {
                ExecutorMode::Idle
            };
            return false;
        }
        if let Some(segment) = self.queue.pop_front() {
            self.begin(segment, 0.0, 0.0);
        }
        if self.mode == ExecutorMode::Idle {
            self.mode = ExecutorMode::Executing;
        }
        true
    }

    /// Makes `segment` the active one, at `t` on its clock, `plan_t0` on its plan's.
    pub(super) fn begin(&mut self, segment: Box<TrajectorySegment>, t: f64, plan_t0: f64) {
        if segment.segment_index == 0 {
            self.expect_grip = false;
        }
        if segment.flags & SEGMENT_SETS_PART_POSE_FLAG != 0 {
            // Validated: the name is text (a copy into a fixed buffer, no allocation).
            let name = segment.object.as_str().and_then(PartName::new);
            self.part_to_place = name.map(|name| PartPlacement {
                name,
                scale: segment.object_scale,
                pose: segment.part_pose.to_isometry(),
            });
        }
        self.active = Some(Active::new(segment, t, plan_t0));
    }

    /// Applies the gripper commands of the waypoints the clock has passed.
    pub(super) fn apply_gripper(&mut self) {
        let Some(active) = self.active.as_mut() else {
            return;
        };
        let waypoints = active.segment.waypoints();
        while active.next_gripper < waypoints.len()
            && waypoints[active.next_gripper].time_from_start_s <= active.t
        {
            let w = &waypoints[active.next_gripper];
            match GripperCommand::try_from(w.gripper) {
                Ok(GripperCommand::Open) => {
                    self.expect_grip = false;
                    self.command.gripper = GripperTarget {
                        width_m: w.gripper_width_m.min(self.settings.stroke_m),
                        close: false,
                    }
                }
                Ok(GripperCommand::Close) => {
                    self.expect_grip = true;
                    self.command.gripper = GripperTarget {
                        width_m: w.gripper_width_m,
                        close: true,
                    }
                }
                _ => {}
            }
            active.next_gripper += 1;
        }
    }

    /// At a segment's end: the next segment of the plan takes over with the clock's
    /// remainder; the plan's last segment finishes it; otherwise the arm waits at the end.
    pub(super) fn hand_over(&mut self) {
        loop {
            let Some(active) = self.active.as_mut() else {
                return;
            };
            let (plan, index) = (active.segment.plan_id, active.segment.segment_index);
            if let Some(switch) = self.switch
                && (switch.plan, switch.segment) == (plan, index)
                && active.t >= switch.at_s
            {
                // The replacement takes over at its time, carrying the clock on.
                let carry = active.t - switch.at_s;
                self.switch = None;
                if let Some(done) = self.active.take() {
                    self.spent.push_back(done.segment);
                }
                self.last_abort = FailureReason::Replaced;
                self.last_aborted_plan = plan;
                (self.abort_joint, self.abort_error) = (0, 0.0);
                if let Some(next) = self.queue.pop_front() {
                    self.begin(next, carry, 0.0);
                }
                self.apply_gripper();
                continue;
            }
            let end = active.end_s();
            if active.t < end {
                return;
            }
            let continues = self
                .queue
                .front()
                .is_some_and(|s| s.plan_id == plan && s.segment_index == index + 1);
            if continues && self.expect_grip && !self.part_attached {
                // The jaws closed and hold nothing: the lift would carry nothing away.
                self.drop_all(FailureReason::GraspMissed);
                self.command.velocities_rad_s = [0.0; 6];
                self.pause = Pause::None;
                self.mode = ExecutorMode::Idle;
                return;
            }
            if continues {
                let carry = active.t - end;
                let plan_t0 = active.plan_t0 + end;
                if let Some(done) = self.active.take() {
                    self.spent.push_back(done.segment);
                }
                if let Some(next) = self.queue.pop_front() {
                    self.begin(next, carry, plan_t0);
                }
                self.apply_gripper();
                continue;
            }
            if active.last_of_plan() {
                if let Some(done) = self.active.take() {
                    // The command stays at the end of the plan.
                    let w = done.segment.waypoints();
                    self.command.positions_rad = w[w.len() - 1].positions_rad;
                    self.command.velocities_rad_s = [0.0; 6];
                    self.spent.push_back(done.segment);
                }
                // Complete once the arm has arrived and the part rests (checked from the
                // next measurement on).
                self.settling = Some(super::Settling {
                    plan,
                    waited_s: 0.0,
                    goal: self.command.positions_rad,
                    arrived: false,
                });
                return;
            }
            active.t = end;
            let standing = self.command.velocities_rad_s.iter().all(|v| *v == 0.0);
            if active.ends_at_rest() || standing {
                self.time_scale = 0.0;
                if self.pause == Pause::None {
                    self.pause = Pause::Underrun;
                    self.target_scale = 0.0;
                }
            } else {
                // Too short to stop on: no path left, so brake and end the plan.
                self.drop_all(FailureReason::Underrun);
                self.pause = Pause::None;
                self.target_scale = self.speed;
                self.mode = ExecutorMode::Stopping;
            }
            return;
        }
    }

    /// A plan's motion has ended and its part rests (or the wait for it ran out).
    pub(super) fn complete(&mut self, plan: u64) {
        self.settling = None;
        self.plans_done += 1;
        self.last_done_plan = plan;
        if self.active.is_none() && self.queue.is_empty() && self.mode == ExecutorMode::Executing {
            self.mode = ExecutorMode::Idle;
        }
    }

    /// Ramps the clock down in time to stop at the segment's end when the plan's next
    /// segment has not arrived.
    pub(super) fn watch_underrun(&mut self, dt_s: f64) {
        let Some(active) = self.active.as_ref() else {
            return;
        };
        if self.pause != Pause::None || active.last_of_plan() || !self.queue.is_empty() {
            return;
        }
        if active.ends_at_rest() {
            return;
        }
        // Trajectory time the clock covers while stopping from its rate (or all that is
        // left when it would not stop), plus a tick of margin.
        let left = active.end_s() - active.t;
        let needed = self
            .stop_prediction(dt_s)
            .map_or(f64::INFINITY, |stop| stop.clock_s + self.time_scale * dt_s);
        if left <= needed {
            self.pause = Pause::Underrun;
            self.target_scale = 0.0;
            self.mode = ExecutorMode::Stopping;
        }
    }

    pub(super) fn clock_stopped(&mut self) {
        self.command.velocities_rad_s = [0.0; 6];
        match self.pause {
            Pause::Stop => {
                self.drop_all(FailureReason::Stopped);
                self.time_scale = self.speed;
                self.target_scale = self.speed;
                self.pause = Pause::None;
            }
            Pause::Underrun => self.underrun_waited_s = 0.0,
            Pause::Operator | Pause::None => {}
        }
        self.mode = ExecutorMode::Holding;
    }

    /// Brakes along the current velocity when no path is left; true while still moving.
    pub(super) fn braking(&mut self, dt_s: f64) -> bool {
        if self.command.velocities_rad_s.iter().all(|v| *v == 0.0) {
            return false;
        }
        for j in 0..6 {
            let v = self.command.velocities_rad_s[j];
            let dv = self.settings.stop_deceleration_rad_s2[j] * dt_s;
            let slower = if v.abs() <= dv {
                0.0
            } else {
                v - dv * v.signum()
            };
            let q = self.command.positions_rad[j] + 0.5 * (v + slower) * dt_s;
            self.command.positions_rad[j] =
                q.clamp(self.settings.lower_rad[j], self.settings.upper_rad[j]);
            self.command.velocities_rad_s[j] = slower;
        }
        true
    }
}
