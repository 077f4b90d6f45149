//! The 2F-85 in the world: palm, fingers and pads as kinematic bodies at the flange pose
//! and jaw opening, and the grasp rule.
//!
//! A grasp is made only when parry's distance query puts *both* pads within
//! `grasp_contact_m` of the part (not on rapier's contact flag, which fires at its
//! prediction distance); the jaws then stop and the part is welded to the hand (it moves
//! as a kinematic body at its grasp pose). Jaws that close where the part is not close
//! on nothing, all the way; the part stays where it is. Opening ends the weld: the part
//! is dynamic again, falls and settles where physics puts it.

use cell_robot::GripperModel;
use nalgebra::Isometry3;
use rapier3d::prelude::*;

use crate::convert::{isometry, pose};
use crate::world::World;

/// What the jaws are told to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawCommand {
    /// Opening to move to (m); when closing, the part's expected width (unused: the jaws
    /// close until they touch).
    pub width_m: f64,
    /// Close on the part.
    pub close: bool,
}

/// Palm, finger +y, finger -y, pad +y, pad -y, as `GripperModel::boxes` orders them.
const PADS: [usize; 2] = [3, 4];

pub(crate) struct Hand {
    gripper: GripperModel,
    bodies: [RigidBodyHandle; 5],
    pad_shape: SharedShape,
    width: f64,
    close: bool,
    /// The part in the flange frame while held.
    held: Option<Isometry3<f64>>,
    /// Only a close that begins with the part in the world grips it: jaws still shut from
    /// an abandoned task do not snatch the next task's part.
    closing_on_part: bool,
    /// False until the bodies were put at a real flange pose (teleported, not swept there).
    placed: bool,
}

impl Hand {
    pub(crate) fn part_placed(&mut self) {
        self.held = None;
        self.closing_on_part = false;
    }
}

impl World {
    /// Puts the hand in the world, jaws fully open.
    pub fn add_hand(&mut self, gripper: GripperModel) {
        let stroke = gripper.stroke_m();
        let boxes = gripper.boxes(stroke);
        let pad_friction = self.settings.friction.pad as f32;
        let bodies = boxes.map(|b| {
            let body = self
                .physics
                .insert_body(RigidBodyBuilder::kinematic_position_based());
            let h = b.half_extents_m;
            self.physics.insert_collider(
                ColliderBuilder::cuboid(h.x as f32, h.y as f32, h.z as f32)
                    .friction(pad_friction)
                    .friction_combine_rule(CoefficientCombineRule::Min),
                Some(body),
            );
            body
        });
        let h = boxes[PADS[0]].half_extents_m;
        self.hand = Some(Hand {
            gripper,
            bodies,
            pad_shape: SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32),
            width: stroke,
            close: false,
            held: None,
            closing_on_part: false,
            placed: false,
        });
    }

    /// One physics step with the flange at `flange` (world) at its end and the jaws told
    /// `command`. Without a hand, a plain step.
    pub fn step_hand(&mut self, flange: &Isometry3<f64>, command: JawCommand) {
        let dt = self.settings.dt_s;
        let Some(hand) = self.hand.as_mut() else {
            self.physics.step();
            return;
        };
        if command.close && !hand.close {
            hand.closing_on_part = true;
        }
        hand.close = command.close;
        if hand.held.is_some() && !command.close {
            hand.held = None;
            if let Some(part) = &self.part {
                self.physics.bodies[part.body].set_body_type(RigidBodyType::Dynamic, true);
            }
        }
        if hand.held.is_none() {
            // Closing goes all the way until the pads touch; opening to the commanded width.
            let goal = if command.close {
                0.0
            } else {
                command.width_m.clamp(0.0, hand.gripper.stroke_m())
            };
            let speed = hand.gripper.config.jaw_speed_m_s * dt;
            hand.width += (goal - hand.width).clamp(-speed, speed);
        }
        for (b, handle) in hand.gripper.boxes(hand.width).iter().zip(hand.bodies) {
            let at = pose(&(flange * b.pose()));
            let body = &mut self.physics.bodies[handle];
            if hand.placed {
                body.set_next_kinematic_position(at);
            } else {
                body.set_position(at, true);
            }
        }
        hand.placed = true;
        if let (Some(held), Some(part)) = (hand.held, &self.part) {
            self.physics.bodies[part.body].set_next_kinematic_position(pose(&(flange * held)));
        }
        self.physics.step();

        let (Some(hand), Some(part)) = (self.hand.as_mut(), &self.part) else {
            return;
        };
        if !(hand.close && hand.closing_on_part && hand.held.is_none()) {
            return;
        }
        let part_pose = *self.physics.bodies[part.body].position();
        let reach = self.settings.grasp_contact_m as f32;
        let touching = PADS.iter().all(|&k| {
            let pad = self.physics.bodies[hand.bodies[k]].position();
            rapier3d::parry::query::distance(pad, &*hand.pad_shape, &part_pose, &*part.shape)
                .is_ok_and(|d| d.distance <= reach)
        });
        if touching {
            hand.held = Some(flange.inverse() * isometry(&part_pose));
            let body = &mut self.physics.bodies[part.body];
            body.set_body_type(RigidBodyType::KinematicPositionBased, true);
            body.set_linvel(Vector::ZERO, false);
            body.set_angvel(Vector::ZERO, false);
        }
    }

    /// The jaw opening (m); fully open without a hand.
    pub fn jaw_width_m(&self) -> f64 {
        self.hand.as_ref().map_or(0.0, |h| h.width)
    }

    /// Whether the pads hold the part.
    pub fn part_held(&self) -> bool {
        self.hand.as_ref().is_some_and(|h| h.held.is_some())
    }
}
