//! One cell's physics world: the table, the support pin, the part as a dynamic body and,
//! when an arm works in it, the 2F-85's palm, fingers and pads as kinematic bodies.
//!
//! - [`World::new`]: a scene ([`Scene`]) under a contact model ([`WorldSettings`]): the
//!   cell's own ([`WorldSettings::cell`]: its pin, its frictions) or the planner's
//!   ([`WorldSettings::planner_model`]: the same pin, a frictionless table).
//! - [`World::place_part`], [`World::step`], [`World::part_pose`], [`World::part_motion`].
//! - [`World::add_hand`] and [`World::step_hand`]: the hand at a flange pose and jaw
//!   command; a grasp is made only when both pads touch the part (see [`crate::hand`]).
//!
//! rapier's defaults are tuned for metre-sized game scenes; at 30 mm parts they mislead
//! (contact recycling slides a resting plate, a 20 mm prediction distance calls a 10 mm gap
//! a contact, a 0.05 m/s sleep threshold freezes a creeping part), so the world sets its own.

use cell_config::CellConfig;
use nalgebra::Isometry3;
use rapier3d::prelude::*;

use crate::convert::{isometry, pose};
use crate::hand::Hand;
use crate::part::{PartShape, Piece};

/// Coulomb friction coefficients; a contact takes the smaller of its two bodies'.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frictions {
    pub table: f64,
    pub pin: f64,
    pub part: f64,
    pub pad: f64,
}

/// How the world steps and what its contacts are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldSettings {
    /// One physics step (s).
    pub dt_s: f64,
    pub substeps: u32,
    pub contact_frequency_hz: f64,
    pub static_contact_frequency_hz: f64,
    pub friction: Frictions,
    pub part_density_kg_m3: f64,
    /// Both pads this close to the part make a grasp (m).
    pub grasp_contact_m: f64,
    /// The hand pushing the part it does not hold this hard is a collision (N): the hand
    /// stops where it is, as a robot's collision detection stops the arm.
    pub hand_collision_force_n: f64,
    /// The pin's top as this model has it.
    pub pin_tip: PinTip,
}

/// The support pin's top.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PinTip {
    /// A cut cylinder: a leaning part touches its rim.
    Flat,
    /// A hemisphere of the pin's radius ending at its length.
    Round,
    /// The planner's model (paper §III-B): the contact is a point on the pin's axis at its
    /// length; a thin rod ending in a 0.25 mm ball stands for it.
    Point,
}

impl PinTip {
    /// The cell file's `pin.tip`; anything but "round" is the flat default (the file is
    /// validated before it gets here).
    pub fn of_cell(cell: &CellConfig) -> Self {
        if cell.pin.tip == "round" {
            PinTip::Round
        } else {
            PinTip::Flat
        }
    }
}

/// Radius of the ball that stands for the planner's point contact (m).
pub const POINT_TIP_RADIUS_M: f64 = 0.00025;

impl WorldSettings {
    /// The cell as its file describes it: its pin and its frictions.
    pub fn cell(cell: &CellConfig) -> Self {
        let p = &cell.physics;
        Self {
            dt_s: 1.0 / p.rate_hz,
            substeps: p.substeps,
            contact_frequency_hz: p.contact_frequency_hz,
            static_contact_frequency_hz: p.static_contact_frequency_hz,
            friction: Frictions {
                table: p.table_friction,
                pin: p.pin_friction,
                part: p.part_friction,
                pad: p.pad_friction,
            },
            part_density_kg_m3: p.part_density_kg_m3,
            grasp_contact_m: p.grasp_contact_m,
            hand_collision_force_n: p.hand_collision_force_n,
            pin_tip: PinTip::of_cell(cell),
        }
    }

    /// The planner's own model of a placement (paper §III): the cell's pin, a
    /// frictionless table, and the planner's friction coefficient at the pin.
    pub fn planner_model(cell: &CellConfig) -> Self {
        let mu = cell.planner.friction_mu;
        Self {
            friction: Frictions {
                table: 0.0,
                pin: mu,
                part: mu,
                pad: cell.physics.pad_friction,
            },
            ..Self::cell(cell)
        }
    }
}

/// The fixed things of a cell (world frame = the arm's base frame, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scene {
    pub table_z_m: f64,
    pub table_x_m: [f64; 2],
    pub table_y_m: [f64; 2],
    pub table_thickness_m: f64,
    /// Where the pin stands (x, y), its length above the table and its radius.
    pub pin: Option<([f64; 2], f64, f64)>,
}

impl Scene {
    /// The table and pin of a cell file, for an arm whose base is at `base` in the
    /// cell's frame (the world of an executor is its arm's base frame).
    pub fn of_cell(cell: &CellConfig, base: [f64; 3]) -> Self {
        let t = &cell.table;
        let p = &cell.pin;
        Self {
            table_z_m: t.surface_z_m - base[2],
            table_x_m: t.x_range_m.map(|x| x - base[0]),
            table_y_m: t.y_range_m.map(|y| y - base[1]),
            table_thickness_m: t.thickness_m,
            pin: Some((
                [p.position_m[0] - base[0], p.position_m[1] - base[1]],
                p.length_m,
                p.radius_m,
            )),
        }
    }
}

/// The part's body and the shape queries use.
pub(crate) struct PartBody {
    pub(crate) body: RigidBodyHandle,
    pub(crate) collider: ColliderHandle,
    pub(crate) shape: SharedShape,
}

/// A cell's physics world.
pub struct World {
    pub(crate) physics: PhysicsWorld,
    pub(crate) settings: WorldSettings,
    pub(crate) part: Option<PartBody>,
    pub(crate) hand: Option<Hand>,
}

impl World {
    /// The scene's table (and pin) under `settings`, with no part.
    pub fn new(scene: &Scene, settings: WorldSettings) -> Self {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        let p = &mut physics.integration_parameters;
        p.dt = settings.dt_s as f32;
        p.num_solver_iterations = settings.substeps.max(1) as usize;
        p.contact_recycling = false;
        // Centimetre scale: 0.05 mm allowed penetration, 0.2 mm prediction distance.
        p.length_unit = 0.01;
        p.contact_softness.natural_frequency = settings.contact_frequency_hz as f32;
        p.static_contact_softness.natural_frequency = settings.static_contact_frequency_hz as f32;

        let f = settings.friction;
        let fixed = |physics: &mut PhysicsWorld, at: Isometry3<f64>, c: ColliderBuilder| {
            let body = physics.insert_body(RigidBodyBuilder::fixed().pose(pose(&at)));
            physics.insert_collider(
                c.friction_combine_rule(CoefficientCombineRule::Min),
                Some(body),
            );
        };
        let [x0, x1] = scene.table_x_m;
        let [y0, y1] = scene.table_y_m;
        let h = scene.table_thickness_m;
        let slab =
            Isometry3::translation((x0 + x1) / 2.0, (y0 + y1) / 2.0, scene.table_z_m - h / 2.0);
        let half = |v: f64| (v / 2.0) as f32;
        fixed(
            &mut physics,
            slab,
            ColliderBuilder::cuboid(half(x1 - x0), half(y1 - y0), half(h)).friction(f.table as f32),
        );
        // The floor a part knocked off the table lands on, a metre below.
        fixed(
            &mut physics,
            Isometry3::translation(0.0, 0.0, scene.table_z_m - 1.0),
            ColliderBuilder::cuboid(5.0, 5.0, 0.05).friction(f.table as f32),
        );
        if let Some(([px, py], length, radius)) = scene.pin {
            let z = scene.table_z_m;
            let (rod_radius, rod_top, tip) = match settings.pin_tip {
                PinTip::Flat => (radius, length, None),
                PinTip::Round => (radius, length - radius, Some((radius, length - radius))),
                PinTip::Point => (
                    POINT_TIP_RADIUS_M,
                    length - POINT_TIP_RADIUS_M,
                    Some((POINT_TIP_RADIUS_M, length - POINT_TIP_RADIUS_M)),
                ),
            };
            let rod = ColliderBuilder::cylinder(half(rod_top), rod_radius as f32)
                .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
                .friction(f.pin as f32);
            fixed(
                &mut physics,
                Isometry3::translation(px, py, z + rod_top / 2.0),
                rod,
            );
            if let Some((r, centre)) = tip {
                fixed(
                    &mut physics,
                    Isometry3::translation(px, py, z + centre),
                    ColliderBuilder::ball(r as f32).friction(f.pin as f32),
                );
            }
        }
        Self {
            physics,
            settings,
            part: None,
            hand: None,
        }
    }

    pub fn settings(&self) -> &WorldSettings {
        &self.settings
    }

    /// Puts `shape` at `pose`, at rest, replacing any part (and letting go of it).
    pub fn place_part(&mut self, shape: &PartShape, at: &Isometry3<f64>) {
        if let Some(old) = self.part.take() {
            self.physics.remove_body(old.body);
        }
        let pieces: Vec<(Pose, SharedShape)> = shape
            .pieces
            .iter()
            .filter_map(|piece| match piece {
                Piece::Box {
                    center,
                    half_extents,
                } => Some((
                    Pose::from_translation(Vector::new(
                        center.x as f32,
                        center.y as f32,
                        center.z as f32,
                    )),
                    SharedShape::cuboid(
                        half_extents.x as f32,
                        half_extents.y as f32,
                        half_extents.z as f32,
                    ),
                )),
                Piece::Convex { points } => {
                    let points: Vec<Vector> = points
                        .iter()
                        .map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32))
                        .collect();
                    SharedShape::convex_hull(&points).map(|s| (Pose::IDENTITY, s))
                }
            })
            .collect();
        let compound = SharedShape::compound(pieces);
        let f = self.settings.friction;
        let body = self.physics.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(pose(at))
                .can_sleep(false)
                .ccd_enabled(true),
        );
        // Through the hand until the hand is clear of it (see `crate::hand`).
        let collider = self.physics.insert_collider(
            ColliderBuilder::new(compound.clone())
                .density(self.settings.part_density_kg_m3 as f32)
                .friction(f.part as f32)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(
                    InteractionGroups::all().with_filter(Group::ALL ^ crate::hand::HAND_GROUP),
                ),
            Some(body),
        );
        self.part = Some(PartBody {
            body,
            collider,
            shape: compound,
        });
        if let Some(hand) = self.hand.as_mut() {
            hand.part_placed();
        }
    }

    /// One physics step.
    pub fn step(&mut self) {
        self.physics.step();
    }

    /// Where the part is (world), if there is one.
    pub fn part_pose(&self) -> Option<Isometry3<f64>> {
        let part = self.part.as_ref()?;
        Some(isometry(self.physics.bodies[part.body].position()))
    }

    /// The part's linear (m/s) and angular (rad/s) speed.
    pub fn part_motion(&self) -> Option<(f64, f64)> {
        let part = self.part.as_ref()?;
        let body = &self.physics.bodies[part.body];
        Some((
            f64::from(body.linvel().length()),
            f64::from(body.angvel().length()),
        ))
    }

    /// The part's mass (kg).
    pub fn part_mass_kg(&self) -> Option<f64> {
        let part = self.part.as_ref()?;
        Some(f64::from(self.physics.bodies[part.body].mass()))
    }
}

impl World {
    /// The part's centre of mass in its own frame (m).
    pub fn part_local_centre(&self) -> Option<nalgebra::Vector3<f64>> {
        let part = self.part.as_ref()?;
        let c = self.physics.bodies[part.body].local_center_of_mass();
        Some(nalgebra::Vector3::new(
            f64::from(c.x),
            f64::from(c.y),
            f64::from(c.z),
        ))
    }
}
