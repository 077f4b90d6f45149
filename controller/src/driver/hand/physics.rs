//! The physics hand: the 2F-85's pads and the part in the cell's rapier world
//! ([`cell_sim`]), stepped on a thread of its own in lockstep with the control ticks.
//! What the driver reports of the jaws and the part is what the world measured at the end
//! of the previous tick.

use std::time::Duration;

use cell_config::CellConfig;
use cell_robot::GripperModel;
use cell_sim::{
    JawCommand, Lockstep, PartPlacement, PhysicsLink, RestRule, Scene, TickInput, TickOutput,
    World, WorldSettings,
};
use nalgebra::Isometry3;

use crate::driver::{DriverHealth, DriverState, GripperHealth, GripperTarget, Joints};

pub struct PhysicsHand {
    link: PhysicsLink,
    driven: bool,
    /// Where a placed part really goes, against where its task says (fault injection).
    placement_offset: nalgebra::Translation3<f64>,
    target: GripperTarget,
    /// A placement to hand over with the next tick.
    pending: Option<PartPlacement>,
    out: TickOutput,
}

impl PhysicsHand {
    /// The cell's world (table, pin) with this hand in it, on its thread; jaws open.
    /// `driven`: the jaws go to the opening they are told (a gripper device reports it)
    /// rather than closing on their own until they touch.
    pub fn new(
        cell: &CellConfig,
        gripper: GripperModel,
        tick_s: f64,
        driven: bool,
    ) -> std::io::Result<Self> {
        let p = &cell.physics;
        // The smallest whole number of equal steps per tick that reaches the rate.
        let steps_per_tick = ((p.rate_hz * tick_s) - 1e-9).ceil().max(1.0) as u32;
        let settings = WorldSettings {
            dt_s: tick_s / f64::from(steps_per_tick),
            ..WorldSettings::cell(cell)
        };
        let stroke = gripper.stroke_m();
        let mut scene = Scene::of_cell(cell, [0.0; 3]);
        scene.table_z_m += p.table_offset_m;
        let [dx, dy, dz] = p.part_offset_m;
        let placement_offset = nalgebra::Translation3::new(dx, dy, dz + p.table_offset_m);
        let mut world = World::new(&scene, settings);
        world.add_hand(gripper);
        let lockstep = Lockstep {
            steps_per_tick,
            tick_s,
            // A quarter tick: the answer is due a whole tick after its input.
            wait: Duration::from_secs_f64(tick_s / 4.0),
            contact_width: driven,
            rest: RestRule {
                speed_m_s: p.rest_speed_m_s,
                angular_speed_rad_s: p.rest_angular_speed_rad_s,
            },
        };
        Ok(Self {
            link: PhysicsLink::spawn(world, lockstep)?,
            driven,
            placement_offset,
            target: GripperTarget {
                width_m: stroke,
                close: false,
            },
            pending: None,
            out: TickOutput {
                jaw_width_m: stroke,
                ..TickOutput::default()
            },
        })
    }

    pub fn width_m(&self) -> f64 {
        self.out.jaw_width_m
    }

    pub fn with_arm(&self, q: Joints, qd: Joints) -> DriverState {
        DriverState {
            positions_rad: q,
            velocities_rad_s: qd,
            gripper_width_m: self.out.jaw_width_m,
            part_pose: self.out.part_pose,
            part_attached: self.out.part_held,
            part_rest_s: if self.out.part_pose.is_some() {
                self.out.part_rest_s
            } else {
                f64::INFINITY
            },
            hand_collisions: self.out.hand_collisions,
            health: DriverHealth::Ready,
            gripper: GripperHealth::Ready,
            jaw_contact_width_m: self.contact_width_m().unwrap_or(-1.0),
            converged: None,
            fresh: true,
        }
    }

    pub fn command(&mut self, target: GripperTarget) {
        self.target = target;
    }

    pub fn step(&mut self, flange: &Isometry3<f64>) {
        let input = TickInput {
            flange: *flange,
            jaw: JawCommand {
                width_m: self.target.width_m,
                close: self.target.close,
                driven: self.driven,
            },
            place: self.pending.take(),
        };
        self.out = self.link.exchange(input);
    }

    pub fn place_part(&mut self, part: &PartPlacement) {
        self.pending = Some(PartPlacement {
            pose: self.placement_offset * part.pose,
            ..*part
        });
    }

    /// Where closing jaws would meet the part (measured when the jaws are driven).
    pub fn contact_width_m(&self) -> Option<f64> {
        let w = self.out.jaw_contact_width_m;
        (w >= 0.0).then_some(w)
    }

    pub fn late(&self) -> (u64, u64) {
        (self.link.late, self.link.dropped)
    }
}
