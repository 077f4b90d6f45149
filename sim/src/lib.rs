//! The simulated cell's physics (rapier3d), behind one world type.
//!
//! - [`World`] ([`world`]): table, support pin and part, under the cell's contact model or
//!   the planner's; [`World::step`], [`World::part_pose`].
//! - The hand ([`hand`], [`hand_step`]): [`World::add_hand`], [`World::step_hand`]: the
//!   2F-85's pads as kinematic bodies; a grasp holds only what both pads touch.
//! - [`PhysicsLink`] ([`thread`]): the world on a thread of its own, in lockstep with a
//!   control loop that never waits on a lock or allocates.
//! - [`placement_drift`] ([`check`]): does a placement stay put?
//! - [`PartShape`] ([`part`]): a part as convex pieces: built-in parts exact, meshes
//!   decomposed.
//!
//! rapier's and glam's types stay inside this crate: callers speak nalgebra.

pub mod check;
mod convert;
pub mod hand;
mod hand_step;
pub mod part;
pub mod thread;
pub mod world;

pub use check::{CHECK_DURATION_S, Drift, STABLE_DEG, STABLE_MM, placement_drift};
pub use hand::JawCommand;
pub use part::{PartError, PartShape, Piece};
pub use thread::{Lockstep, PartName, PartPlacement, PhysicsLink, RestRule, TickInput, TickOutput};
pub use world::{Frictions, PinTip, Scene, World, WorldSettings};

#[cfg(test)]
mod tests;
