//! The 2F-85 as the world holds it: its jaw command, its kinematic bodies and what they
//! remember between steps (the jaw opening, the weld to a held part, a collision stop,
//! the push on a free part). A leaf: [`crate::world`] keeps one, [`crate::hand_step`]
//! moves it each step and says what the grasp rule is.

use cell_robot::GripperModel;
use nalgebra::Isometry3;
use rapier3d::prelude::*;

/// What the jaws are told to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawCommand {
    /// Opening to move to (m); when closing, the part's expected width (unused: the jaws
    /// close until they touch).
    pub width_m: f64,
    /// Close on the part.
    pub close: bool,
    /// The jaws go to `width_m` (a gripper device says where its fingers are) instead of
    /// closing on their own until they touch; a close still grips what the pads touch.
    pub driven: bool,
}

/// Palm, finger +y, finger -y, pad +y, pad -y, as `GripperModel::boxes` orders them.
pub(crate) const PADS: [usize; 2] = [3, 4];

/// The collision group of the hand's bodies.
pub(crate) const HAND_GROUP: Group = Group::GROUP_2;

pub(crate) struct Hand {
    pub(crate) gripper: GripperModel,
    pub(crate) bodies: [RigidBodyHandle; 5],
    pub(crate) colliders: [ColliderHandle; 5],
    pub(crate) shapes: [SharedShape; 5],
    /// The part was just placed and may overlap the hand: they do not touch until the
    /// hand is clear of it.
    pub(crate) phased: bool,
    /// A part was placed while the jaws were closed: they stay as they are until they are
    /// told something else, so a close meant for the last part does not squeeze this one.
    pub(crate) jaws_kept: bool,
    pub(crate) pad_shape: SharedShape,
    pub(crate) width: f64,
    pub(crate) close: bool,
    /// The part in the flange frame while held.
    pub(crate) held: Option<Isometry3<f64>>,
    /// Only a close that begins with the part in the world grips it: jaws still shut from
    /// an abandoned task do not snatch the next task's part.
    pub(crate) closing_on_part: bool,
    /// False until the bodies were put at a real flange pose (teleported, not swept there).
    pub(crate) placed: bool,
    /// Where a collision stopped the flange; the hand stays there until the next part.
    pub(crate) stopped_at: Option<Isometry3<f64>>,
    /// The flange of the step before the last.
    pub(crate) before: Isometry3<f64>,
    /// Collisions since the world began.
    pub(crate) collisions: u32,
    /// How hard the hand pushed the part it does not hold: the mean force over the last
    /// [`PUSH_WINDOW_S`] (N), from the impulses of each step in `impulses`.
    pub(crate) push_n: f64,
    pub(crate) impulses: [f64; PUSH_WINDOW_STEPS_MAX],
    pub(crate) next_impulse: usize,
}

/// The span the hand's push is averaged over (s).
pub const PUSH_WINDOW_S: f64 = 0.02;
/// The most steps that span holds (20 ms at 3.2 kHz).
pub(crate) const PUSH_WINDOW_STEPS_MAX: usize = 64;

impl Hand {
    pub(crate) fn part_placed(&mut self) {
        self.phased = true;
        self.impulses = [0.0; PUSH_WINDOW_STEPS_MAX];
        self.jaws_kept = self.close;
        self.held = None;
        self.closing_on_part = false;
        if self.stopped_at.take().is_some() {
            // The arm has moved on since the stop: go to it, not through what is between.
            self.placed = false;
        }
    }
}
