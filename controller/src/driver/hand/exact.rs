//! The exact hand (`[physics] enabled = false`): a jaw of finite speed, and a part that
//! attaches when the jaws close near it and stays exactly where it is released. Nothing is
//! measured: a task's pose error is zero by construction. Tests that need an exact attach
//! use it; the cell runs the physics hand by default.

use cell_robot::GripperModel;
use nalgebra::Isometry3;

use crate::driver::{DriverHealth, DriverState, GripperHealth, GripperTarget, Joints};

/// The jaws only grip a part whose frame is this close to the grasp centre (m): parts are
/// smaller than the stroke, so a grasp centre this far away misses them.
const GRIP_REACH_M: f64 = 0.15;

/// The simulated gripper and part, attached by rule.
pub struct ExactHand {
    pub(crate) gripper: GripperModel,
    width: f64,
    target: GripperTarget,
    part: Option<Isometry3<f64>>,
    /// The part in the flange frame while held.
    held: Option<Isometry3<f64>>,
    /// Whether the jaws have been told to close since the part was placed: only a close
    /// that begins with the part in the scene grips it. Jaws still shut from an abandoned
    /// task do not snatch a new task's part placed near them.
    closing_on_part: bool,
    /// The part's frame lay within the jaws' reach at the last step.
    within_reach: bool,
}

impl ExactHand {
    /// Jaws fully open, no part.
    pub fn new(gripper: GripperModel) -> Self {
        let stroke = gripper.stroke_m();
        Self {
            gripper,
            width: stroke,
            target: GripperTarget {
                width_m: stroke,
                close: false,
            },
            part: None,
            held: None,
            closing_on_part: false,
            within_reach: false,
        }
    }

    pub fn width_m(&self) -> f64 {
        self.width
    }

    pub fn part_pose(&self) -> Option<Isometry3<f64>> {
        self.part
    }

    pub fn part_attached(&self) -> bool {
        self.held.is_some()
    }

    /// Where closing jaws meet the part: held, the opening they hold it at; closing on a
    /// part within reach, the width the close expects (this model has no geometry).
    pub fn contact_width_m(&self) -> Option<f64> {
        if self.held.is_some() {
            return Some(self.width);
        }
        (self.target.close && self.within_reach).then_some(self.target.width_m)
    }

    /// The measurement of an arm at `q` moving at `qd` with this hand: ready and fresh.
    pub fn with_arm(&self, q: Joints, qd: Joints) -> DriverState {
        DriverState {
            positions_rad: q,
            velocities_rad_s: qd,
            gripper_width_m: self.width,
            part_pose: self.part,
            part_attached: self.held.is_some(),
            // Placed parts never move on their own here.
            part_rest_s: f64::INFINITY,
            // The exact hand goes through parts.
            hand_collisions: 0,
            health: DriverHealth::Ready,
            gripper: GripperHealth::Ready,
            jaw_contact_width_m: self.contact_width_m().unwrap_or(-1.0),
            converged: None,
            fresh: true,
        }
    }

    /// The jaws' new target, applied from the next step on.
    pub fn command(&mut self, target: GripperTarget) {
        if target.close && !self.target.close {
            self.closing_on_part = true;
        }
        self.target = target;
    }

    /// Moves the jaw for `dt_s` with the flange at `flange` (world), and a held part with it.
    pub fn step(&mut self, dt_s: f64, flange: &Isometry3<f64>) {
        let speed = self.gripper.config.jaw_speed_m_s;
        let tcp = flange * self.gripper.tcp();
        let within_reach = self.part.is_some_and(|p| {
            (p.translation.vector - tcp.translation.vector).norm() <= GRIP_REACH_M
        });
        self.within_reach = within_reach;
        // Closing on a part stops at the part; closing on nothing goes all the way.
        let goal = if self.target.close && !within_reach {
            0.0
        } else {
            self.target.width_m.clamp(0.0, self.gripper.stroke_m())
        };
        let delta = (goal - self.width).clamp(-speed * dt_s, speed * dt_s);
        self.width += delta;
        let at_goal = (goal - self.width).abs() < 1e-9;
        if self.target.close
            && self.closing_on_part
            && within_reach
            && at_goal
            && self.held.is_none()
            && let Some(part) = self.part
        {
            self.held = Some(flange.inverse() * part);
        }
        if !self.target.close && self.held.is_some() && delta > 0.0 {
            self.held = None;
        }
        if let Some(held) = self.held {
            self.part = Some(flange * held);
        }
    }

    /// The scene now has the part resting at `pose` (a new task's part): whatever the jaws
    /// held before is let go, and only a close commanded from now on grips it.
    pub fn place_part(&mut self, pose: Isometry3<f64>) {
        self.held = None;
        self.closing_on_part = false;
        self.part = Some(pose);
    }
}
