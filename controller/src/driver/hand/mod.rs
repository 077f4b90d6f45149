//! The simulated 2F-85 and the part beside any arm: the arm (the simulated servos or a
//! real controller over EGM) supplies the flange pose, the hand does the rest, so `cell
//! run`'s part tracking works over both.
//!
//! - [`PhysicsHand`] (default, `[physics] enabled = true`): pads and part in a rapier
//!   world on a thread of its own; a grasp holds what both pads touch, a released part
//!   falls and settles, the part's pose is measured.
//! - [`ExactHand`] (`enabled = false`): the part attaches by rule and stays exactly where
//!   it is released.
//!
//! With `[gripper] driver = "robotiq"` a real (or simulated, over the wire) 2F-85 moves
//! the jaws: the model's jaws follow the opening it reports, and a part counts as held
//! only when the gripper also reports an object (gOBJ).

mod exact;
mod physics;

pub use exact::ExactHand;
pub use physics::PhysicsHand;

use cell_config::CellConfig;
use cell_robot::GripperModel;
use cell_sim::PartPlacement;
use nalgebra::Isometry3;

use cell_gripper::robotiq::Object;

use super::robotiq::{GripperReport, RobotiqLink, RobotiqSettings};
use super::{DriverState, GripperTarget, Joints};

/// What models the jaws and the part.
#[allow(clippy::large_enum_variant)]
pub enum HandModel {
    Exact(ExactHand),
    Physics(PhysicsHand),
}

/// The hand an arm's driver carries: the part's model, and the gripper that moves the
/// jaws (the model's own, or a Robotiq 2F-85 over Modbus whose reported opening the
/// model's jaws then follow). One per driver for the process's life.
pub struct Hand {
    pub model: HandModel,
    robotiq: Option<RobotiqLink>,
    /// The executor's last jaw target.
    target: GripperTarget,
    report: GripperReport,
    /// Told to open after a close, and the gripper still reports the grip.
    releasing: bool,
}

/// How far past the opening a 2F-85 reports on an object the model's jaws are told to
/// close (m): a gripping finger presses on what it holds.
const SQUEEZE_M: f64 = 0.001;

impl Hand {
    /// The model's jaws, no gripper device.
    pub fn simulated(model: HandModel) -> Self {
        let width = match &model {
            HandModel::Exact(h) => h.width_m(),
            HandModel::Physics(h) => h.width_m(),
        };
        Self {
            model,
            robotiq: None,
            target: GripperTarget {
                width_m: width,
                close: false,
            },
            report: GripperReport {
                width_m: width,
                ..GripperReport::default()
            },
            releasing: false,
        }
    }

    pub fn exact(hand: ExactHand) -> Self {
        Self::simulated(HandModel::Exact(hand))
    }

    /// The hand the cell file asks for, for the `index`-th arm and a loop ticking every
    /// `tick_s`: the physics hand starts its thread here; a Robotiq gripper is connected,
    /// activated and calibrated here (an error says why it could not be).
    pub fn for_cell(cell: &CellConfig, tick_s: f64, index: usize) -> anyhow::Result<Self> {
        let gripper = GripperModel::new(cell.gripper.clone());
        let robotiq = cell.gripper.driver == "robotiq";
        let model = if cell.physics.enabled {
            HandModel::Physics(PhysicsHand::new(cell, gripper, tick_s, robotiq)?)
        } else {
            HandModel::Exact(ExactHand::new(gripper))
        };
        let mut hand = Self::simulated(model);
        if robotiq {
            let link = RobotiqLink::start(RobotiqSettings::of_cell(cell, index)?)?;
            hand.report = link.latest();
            hand.robotiq = Some(link);
        }
        Ok(hand)
    }

    pub fn width_m(&self) -> f64 {
        match (&self.robotiq, &self.model) {
            (Some(_), _) => self.report.width_m,
            (None, HandModel::Exact(h)) => h.width_m(),
            (None, HandModel::Physics(h)) => h.width_m(),
        }
    }

    /// The measurement of an arm at `q` moving at `qd` with this hand: ready and fresh.
    pub fn with_arm(&self, q: Joints, qd: Joints) -> DriverState {
        let state = match &self.model {
            HandModel::Exact(h) => h.with_arm(q, qd),
            HandModel::Physics(h) => h.with_arm(q, qd),
        };
        let Some(_) = &self.robotiq else {
            return state;
        };
        DriverState {
            gripper_width_m: self.report.width_m,
            // Held by the model's jaws and felt by the gripper's: gOBJ says contact.
            part_attached: state.part_attached && self.report.object == Object::ContactClosing,
            gripper: self.report.health,
            ..state
        }
    }

    /// The jaws' new target, applied from the next step on.
    pub fn command(&mut self, target: GripperTarget) {
        self.releasing |= self.target.close && !target.close;
        self.target = target;
        match (&mut self.robotiq, &mut self.model) {
            (Some(link), _) => link.command(target),
            (None, HandModel::Exact(h)) => h.command(target),
            (None, HandModel::Physics(h)) => h.command(target),
        }
    }

    /// Lets `dt_s` pass with the flange at `flange` (world) at its end.
    pub fn step(&mut self, dt_s: f64, flange: &Isometry3<f64>) {
        if let Some(link) = self.robotiq.as_mut() {
            // The model's jaws go where the gripper says its fingers are.
            self.report = link.poll();
            let model_width = match &self.model {
                HandModel::Exact(h) => h.width_m(),
                HandModel::Physics(h) => h.width_m(),
            };
            self.releasing &= !self.target.close && self.report.object == Object::ContactClosing;
            let width_m = if self.releasing {
                // Told to open: the jaws never close further on a report from before
                // the open reached the gripper (it would squeeze a released part).
                self.report.width_m.max(model_width)
            } else if self.report.object == Object::ContactClosing {
                self.report.width_m - SQUEEZE_M
            } else {
                self.report.width_m
            };
            let follow = GripperTarget {
                width_m: width_m.max(0.0),
                close: self.target.close,
            };
            match &mut self.model {
                HandModel::Exact(h) => h.command(GripperTarget {
                    width_m: self.target.width_m,
                    ..follow
                }),
                HandModel::Physics(h) => h.command(follow),
            }
        }
        match &mut self.model {
            HandModel::Exact(h) => h.step(dt_s, flange),
            HandModel::Physics(h) => h.step(flange),
        }
    }

    /// A new task's part rests at `part.pose`: whatever the jaws held is let go, and only
    /// a close commanded from now on grips it.
    pub fn place_part(&mut self, part: &PartPlacement) {
        match &mut self.model {
            HandModel::Exact(h) => h.place_part(part.pose),
            HandModel::Physics(h) => h.place_part(part),
        }
    }

    /// A reset: a Robotiq gripper is activated anew (clearing its fault).
    pub fn reset(&mut self) {
        if let Some(link) = self.robotiq.as_mut() {
            link.reactivate();
            self.report = link.latest();
        }
    }

    /// The opening at which closing jaws would meet the part as the model has it (m),
    /// when one lies between the pads.
    pub fn contact_width_m(&self) -> Option<f64> {
        match &self.model {
            HandModel::Exact(h) => h.contact_width_m(),
            HandModel::Physics(h) => h.contact_width_m(),
        }
    }

    /// What the Robotiq link counted, when there is one.
    pub fn gripper_counters(&self) -> Option<cell_gripper::client::Counters> {
        self.robotiq.as_ref().map(|l| l.latest().counters)
    }

    /// Ticks on which the physics thread's answer came late, and inputs it dropped.
    pub fn physics_late(&self) -> (u64, u64) {
        match &self.model {
            HandModel::Exact(_) => (0, 0),
            HandModel::Physics(h) => h.late(),
        }
    }
}
