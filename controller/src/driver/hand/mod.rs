//! The simulated 2F-85 and the part beside any arm: the arm (the simulated servos or a
//! real controller over EGM) supplies the flange pose, the hand does the rest, so `cell
//! run`'s part tracking works over both.
//!
//! - [`PhysicsHand`] (default, `[physics] enabled = true`): pads and part in a rapier
//!   world on a thread of its own; a grasp holds what both pads touch, a released part
//!   falls and settles, the part's pose is measured.
//! - [`ExactHand`] (`enabled = false`): the part attaches by rule and stays exactly where
//!   it is released.

mod exact;
mod physics;

pub use exact::ExactHand;
pub use physics::PhysicsHand;

use cell_config::CellConfig;
use cell_robot::GripperModel;
use cell_sim::PartPlacement;
use nalgebra::Isometry3;

use super::{DriverState, GripperTarget, Joints};

/// The hand an arm's driver carries. One per driver for the process's life, so the
/// variants' sizes (the physics hand keeps a placement in a fixed buffer) do not matter.
#[allow(clippy::large_enum_variant)]
pub enum Hand {
    Exact(ExactHand),
    Physics(PhysicsHand),
}

impl Hand {
    /// The hand the cell file asks for, for a loop ticking every `tick_s`: the physics
    /// hand starts its thread here.
    pub fn for_cell(cell: &CellConfig, tick_s: f64) -> std::io::Result<Self> {
        let gripper = GripperModel::new(cell.gripper.clone());
        Ok(if cell.physics.enabled {
            Hand::Physics(PhysicsHand::new(cell, gripper, tick_s)?)
        } else {
            Hand::Exact(ExactHand::new(gripper))
        })
    }

    pub fn width_m(&self) -> f64 {
        match self {
            Hand::Exact(h) => h.width_m(),
            Hand::Physics(h) => h.width_m(),
        }
    }

    /// The measurement of an arm at `q` moving at `qd` with this hand: ready and fresh.
    pub fn with_arm(&self, q: Joints, qd: Joints) -> DriverState {
        match self {
            Hand::Exact(h) => h.with_arm(q, qd),
            Hand::Physics(h) => h.with_arm(q, qd),
        }
    }

    /// The jaws' new target, applied from the next step on.
    pub fn command(&mut self, target: GripperTarget) {
        match self {
            Hand::Exact(h) => h.command(target),
            Hand::Physics(h) => h.command(target),
        }
    }

    /// Lets `dt_s` pass with the flange at `flange` (world) at its end.
    pub fn step(&mut self, dt_s: f64, flange: &Isometry3<f64>) {
        match self {
            Hand::Exact(h) => h.step(dt_s, flange),
            Hand::Physics(h) => h.step(flange),
        }
    }

    /// A new task's part rests at `part.pose`: whatever the jaws held is let go, and only
    /// a close commanded from now on grips it.
    pub fn place_part(&mut self, part: &PartPlacement) {
        match self {
            Hand::Exact(h) => h.place_part(part.pose),
            Hand::Physics(h) => h.place_part(part),
        }
    }

    /// Ticks on which the physics thread's answer came late, and inputs it dropped.
    pub fn physics_late(&self) -> (u64, u64) {
        match self {
            Hand::Exact(_) => (0, 0),
            Hand::Physics(h) => h.late(),
        }
    }
}
