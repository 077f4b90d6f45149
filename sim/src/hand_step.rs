//! The 2F-85 in the world, a step at a time ([`World::add_hand`], [`World::step_hand`]):
//! palm, fingers and pads as kinematic bodies at the flange pose and jaw opening, and the
//! grasp rule. The hand's own state is [`crate::hand::Hand`].
//!
//! A grasp is made only when parry's distance query puts *both* pads within
//! `grasp_contact_m` of the part (not on rapier's contact flag, which fires at its
//! prediction distance); the jaws then stop and the part is welded to the hand (it moves
//! as a kinematic body at its grasp pose). Jaws that close where the part is not close
//! on nothing, all the way; the part stays where it is. Opening ends the weld: the part
//! is dynamic again, falls and settles where physics puts it.
//!
//! The hand is kinematic: it goes where the arm puts it, whatever is in the way. A real
//! arm landing a finger on a part would crush it or stop on its collision detection; here
//! the hand measures how hard it pushes a part it does not hold: the contact impulses of
//! its boxes against the part over the last 20 ms, as a mean force. Above
//! `hand_collision_force_n` the step is undone for the part, the hand stops where the
//! step began and a collision is counted, as the arm's collision detection would stop
//! it. (A mean over 20 ms, not one step's force: a lid sliding off the pin onto the
//! retreating fingers hits them with 100 N for two steps, 0.2 N·s, which no robot's
//! collision detection would call a crash; a landing finger's first step alone is
//! 1.6 N·s, over the 0.4 N·s that 20 N for 20 ms allows.) It stays
//! stopped until the next part is placed (a new task), so the part is left where the
//! finger found it, not pressed through the table. (A kinematic hand is infinitely stiff:
//! the first step of a landing finger pushes with a thousand newtons, a sideways push of
//! the closing jaws with well under one, so the rule does not hinge on the exact figure.)
//!
//! A new part is set in the world by fiat (a new task's part where its task says). Where
//! that overlaps the hand (an arm left standing at the last task's grasp, say), the part
//! passes through the hand until the hand has moved clear of it, as an operator would
//! set it down only once the hand is out of the way; from then on they touch as usual.

use cell_robot::GripperModel;
use nalgebra::Isometry3;
use rapier3d::prelude::*;

use crate::convert::{isometry, pose};
use crate::hand::{HAND_GROUP, Hand, JawCommand, PADS, PUSH_WINDOW_S, PUSH_WINDOW_STEPS_MAX};
use crate::world::World;

/// A free part's pose and velocities before a step, to undo the step with.
type FreePart = Option<(Pose, Vector, AngVector)>;

impl World {
    /// Puts the hand in the world, jaws fully open.
    pub fn add_hand(&mut self, gripper: GripperModel) {
        let stroke = gripper.stroke_m();
        let boxes = gripper.boxes(stroke);
        let pad_friction = self.settings.friction.pad as f32;
        let handles = boxes.map(|b| {
            let body = self
                .physics
                .insert_body(RigidBodyBuilder::kinematic_position_based());
            let h = b.half_extents_m;
            let collider = self.physics.insert_collider(
                ColliderBuilder::cuboid(h.x as f32, h.y as f32, h.z as f32)
                    .friction(pad_friction)
                    .friction_combine_rule(CoefficientCombineRule::Min)
                    .collision_groups(InteractionGroups::all().with_memberships(HAND_GROUP)),
                Some(body),
            );
            (body, collider)
        });
        let shapes = boxes.map(|b| {
            let h = b.half_extents_m;
            SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32)
        });
        let h = boxes[PADS[0]].half_extents_m;
        self.hand = Some(Hand {
            gripper,
            bodies: handles.map(|(body, _)| body),
            colliders: handles.map(|(_, collider)| collider),
            shapes,
            phased: false,
            jaws_kept: false,
            pad_shape: SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32),
            width: stroke,
            close: false,
            held: None,
            closing_on_part: false,
            placed: false,
            stopped_at: None,
            before: Isometry3::identity(),
            collisions: 0,
            push_n: 0.0,
            impulses: [0.0; PUSH_WINDOW_STEPS_MAX],
            next_impulse: 0,
        });
    }

    /// One physics step with the flange at `flange` (world) at its end and the jaws told
    /// `command`. Without a hand, a plain step.
    pub fn step_hand(&mut self, flange: &Isometry3<f64>, command: JawCommand) {
        if self.hand.is_none() {
            self.physics.step();
            return;
        }
        self.command_jaws(command);
        let Some((flange, before, free_part)) = self.move_hand(flange) else {
            return;
        };
        self.physics.step();
        if !self.measure_push(before, free_part) {
            self.grip_if_touching(&flange);
        }
    }

    /// The jaws take `command`: an open releases a held part; the opening moves at the
    /// jaws' speed (closing all the way until the pads touch).
    fn command_jaws(&mut self, command: JawCommand) {
        let dt = self.settings.dt_s;
        let Some(hand) = self.hand.as_mut() else {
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
        hand.jaws_kept &= command.close;
        if hand.held.is_none() && !hand.jaws_kept {
            // Closing goes all the way until the pads touch; opening to the commanded width.
            let goal = if command.close && !command.driven {
                0.0
            } else {
                command.width_m.clamp(0.0, hand.gripper.stroke_m())
            };
            let speed = hand.gripper.config.jaw_speed_m_s * dt;
            hand.width += (goal - hand.width).clamp(-speed, speed);
        }
    }

    /// Puts the hand's bodies (and a held part) where the flange will be at the step's end.
    /// Returns the flange it used (where a collision stopped the arm, if one did), the
    /// flange of the step before, and the free part's state before the step (to undo a
    /// step that crashed the hand into it).
    fn move_hand(
        &mut self,
        flange: &Isometry3<f64>,
    ) -> Option<(Isometry3<f64>, Isometry3<f64>, FreePart)> {
        let hand = self.hand.as_mut()?;
        // A collision stopped the arm: the hand stays there, whatever the flange does.
        let flange = hand.stopped_at.unwrap_or(*flange);
        let targets = hand
            .gripper
            .boxes(hand.width)
            .map(|b| pose(&(flange * b.pose())));
        if let (true, Some(part)) = (hand.phased, &self.part) {
            let part_at = *self.physics.bodies[part.body].position();
            let overlaps = targets.iter().zip(&hand.shapes).any(|(at, shape)| {
                match rapier3d::parry::query::intersection_test(
                    at,
                    &**shape,
                    &part_at,
                    &*part.shape,
                ) {
                    Ok(test) => test.intersecting,
                    // Not a pair parry can test: keep them apart.
                    Err(_) => true,
                }
            });
            if !overlaps {
                hand.phased = false;
                self.physics.colliders[part.collider]
                    .set_collision_groups(InteractionGroups::all());
            }
        }
        for (at, handle) in targets.into_iter().zip(hand.bodies) {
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
        let before = std::mem::replace(&mut hand.before, flange);
        let free_part = match (&hand.held, &self.part) {
            (None, Some(part)) => {
                let body = &self.physics.bodies[part.body];
                Some((*body.position(), body.linvel(), body.angvel()))
            }
            _ => None,
        };
        Some((flange, before, free_part))
    }

    /// After the step: the hand's push on the free part, averaged over [`PUSH_WINDOW_S`].
    /// Above the cell's collision force the arm stops on the contact, not in it: the step
    /// is undone for the part, the hand goes back to `before` and a collision is counted.
    /// True when that happened (or there is no part).
    fn measure_push(&mut self, before: Isometry3<f64>, free_part: FreePart) -> bool {
        let dt = self.settings.dt_s;
        let (Some(hand), Some(part)) = (self.hand.as_mut(), &self.part) else {
            return true;
        };
        let window = ((PUSH_WINDOW_S / dt).round() as usize).clamp(1, PUSH_WINDOW_STEPS_MAX);
        let impulse: f32 = match free_part {
            Some(_) => hand
                .colliders
                .iter()
                .filter_map(|&c| self.physics.narrow_phase.contact_pair(c, part.collider))
                .map(|pair| pair.total_impulse_magnitude())
                .sum(),
            None => 0.0,
        };
        hand.impulses[hand.next_impulse % window] = f64::from(impulse);
        hand.next_impulse = (hand.next_impulse + 1) % window;
        hand.push_n = hand.impulses[..window].iter().sum::<f64>() / (window as f64 * dt);
        let Some((at, linvel, angvel)) = free_part else {
            return false;
        };
        let crashed =
            hand.push_n > self.settings.hand_collision_force_n && hand.stopped_at.is_none();
        if !crashed {
            return false;
        }
        hand.stopped_at = Some(before);
        hand.before = before;
        hand.collisions += 1;
        let body = &mut self.physics.bodies[part.body];
        body.set_position(at, true);
        body.set_linvel(linvel, true);
        body.set_angvel(angvel, true);
        for (b, handle) in hand.gripper.boxes(hand.width).iter().zip(hand.bodies) {
            self.physics.bodies[handle].set_position(pose(&(before * b.pose())), true);
        }
        true
    }

    /// The grasp rule: closing jaws that began on a part in the world weld it to the hand
    /// once both pads are within `grasp_contact_m` of it.
    fn grip_if_touching(&mut self, flange: &Isometry3<f64>) {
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

    /// The opening at which the closing pads would meet the part as it lies now (m): each
    /// pad swept along its closing direction onto the part; none unless both would touch
    /// it before the jaws shut. While the part is held, the opening it is held at.
    pub fn jaw_contact_width_m(&self) -> Option<f64> {
        let (hand, part) = (self.hand.as_ref()?, self.part.as_ref()?);
        if hand.held.is_some() {
            return Some(hand.width);
        }
        let part_at = self.physics.bodies[part.body].position();
        let reach = (hand.width / 2.0) as f32;
        let mut travel = 0.0;
        // Pad +y closes towards -y, pad -y towards +y (the flange frame's y).
        for (k, sign) in [(PADS[0], -1.0_f32), (PADS[1], 1.0)] {
            let pad_at = self.physics.bodies[hand.bodies[k]].position();
            let direction = pad_at.rotation * Vector::new(0.0, sign, 0.0);
            let hit = rapier3d::parry::query::cast_shapes(
                pad_at,
                direction,
                &*hand.pad_shape,
                part_at,
                Vector::ZERO,
                &*part.shape,
                rapier3d::parry::query::ShapeCastOptions::with_max_time_of_impact(reach),
            )
            .ok()??;
            travel += f64::from(hit.time_of_impact);
        }
        Some((hand.width - travel).max(0.0))
    }

    /// The jaw opening (m); fully open without a hand.
    pub fn jaw_width_m(&self) -> f64 {
        self.hand.as_ref().map_or(0.0, |h| h.width)
    }

    /// Collisions of the hand with the part since the world began (see the module notes).
    pub fn hand_collisions(&self) -> u32 {
        self.hand.as_ref().map_or(0, |h| h.collisions)
    }

    /// How hard the hand pushes the part it does not hold: the mean force over the last
    /// [`PUSH_WINDOW_S`] (N).
    pub fn hand_push_n(&self) -> f64 {
        self.hand.as_ref().map_or(0.0, |h| h.push_n)
    }

    /// Whether the pads hold the part.
    pub fn part_held(&self) -> bool {
        self.hand.as_ref().is_some_and(|h| h.held.is_some())
    }
}
