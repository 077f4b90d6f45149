//! Putting a held part down: the recovery after a task was aborted with the part in the
//! hand. The part goes into the nearest stable placement (planar, or on the pin) the hand
//! can reach with the grip it has (measured, not the grasp the plan meant: a part slips in a physics grip), then
//! the hand opens, backs off and goes home.

use cell_ipc::GripperCommand;
use nalgebra::{Isometry3, Translation3, Vector3};

use super::{MotionPlan, Move, MoveBuilder, MoveContext, MoveKind, PartState};
use crate::cell::CellModel;
use crate::collision::CollisionWorld;
use crate::graph::{GRASP_CLEARANCE_M, Moment, PartPlan};
use crate::grasp::Grasp;
use crate::kinematics::Joints;
use crate::placement::PlacementKind;
use crate::plan::moment;

/// Spots tried around the part's position (m) and yaws (rad) about each placement's
/// present yaw: nearest first.
const OFFSETS_M: [[f64; 2]; 9] = [
    [0.0, 0.0],
    [0.06, 0.0],
    [-0.06, 0.0],
    [0.0, 0.06],
    [0.0, -0.06],
    [0.12, 0.0],
    [-0.12, 0.0],
    [0.0, 0.12],
    [0.0, -0.12],
];
const YAW_STEPS: usize = 12;

/// A put-down found: its motion and where the part will rest.
#[derive(Debug, Clone)]
pub struct PutDown {
    pub motion: MotionPlan,
    /// Planar (on the table) or pin (leaning on the pin) ...
    pub kind: PlacementKind,
    /// ... and the index into the part's placements of that kind.
    pub placement: usize,
    /// The part's world pose once released.
    pub part_world: Isometry3<f64>,
}

/// A part in the hand where a stop left it: the joints, the grip as measured and what the
/// moves that put it down need.
pub struct Hold<'a> {
    builder: MoveBuilder<'a>,
    cell: &'a CellModel,
    /// The arm's joints now.
    pub q: Joints,
    /// The part's world pose now.
    pub part_world: Isometry3<f64>,
    /// The grasp the hand holds the part with: the precomputed grasp nearest the measured
    /// one (its id), moved to the measured pose.
    pub grip: Grasp,
    carried: MoveContext,
    /// The jaws' opening on release.
    open_m: f64,
    /// Straight up by the lift distance from `q`, and the joints at its top.
    up: Option<(Vec<Joints>, Joints)>,
}

impl<'a> Hold<'a> {
    /// The part of `part` held at joints `q` and resting in the hand at `part_world`;
    /// `None` for a part with no grasps.
    pub fn new(
        part: &'a PartPlan,
        cell: &'a CellModel,
        world: &'a CollisionWorld,
        q: &Joints,
        part_world: &Isometry3<f64>,
    ) -> Option<Self> {
        let flange = *cell.links_in_world(q).get(cell.robot.flange_link());
        let flange_in_part = part_world.inverse() * flange;
        let grip = measured_grip(part, cell, &flange_in_part)?;
        let builder = MoveBuilder::new(&part.object.solid, cell, world);
        let carried = MoveContext {
            part: PartState::Carried(flange_in_part.inverse()),
            opening_m: grip.width_m,
        };
        let up = lift_straight_up(cell, &builder, q, &carried);
        Some(Self {
            open_m: (grip.width_m + 2.0 * GRASP_CLEARANCE_M).min(cell.gripper.stroke_m()),
            builder,
            cell,
            q: *q,
            part_world: *part_world,
            grip,
            carried,
            up,
        })
    }

    /// The moves (of transfer 0) that put the part down at `at`, whose moment with the
    /// grip is `m`: from where the stop left the hand straight to the lift pose (or first
    /// straight up, as a part stopped low may touch the table, and then there), the
    /// straight place, the release and the straight retreat, ending at `m.retreat`.
    /// `None` when one of them is blocked.
    pub fn place_at(&self, at: &Isometry3<f64>, m: &Moment) -> Option<Vec<Move>> {
        let (builder, carried) = (&self.builder, &self.carried);
        let resting = MoveContext {
            part: PartState::Resting(*at),
            opening_m: self.open_m,
        };
        let mut moves = Vec::new();
        let carry = match builder.joint_move(&self.q, &m.lift, carried) {
            Ok(path) => path,
            Err(_) => {
                let (lift, clear) = self.up.as_ref()?;
                let path = builder.joint_move(clear, &m.lift, carried).ok()?;
                moves.push(builder.timed(MoveKind::Lift, 0, lift.clone(), carried.clone(), None));
                path
            }
        };
        moves.push(builder.timed(MoveKind::Transfer, 0, carry, carried.clone(), None));
        let down = builder.straight(&m.lift, &m.grasp, carried).ok()?;
        moves.push(builder.timed(MoveKind::Place, 0, down, carried.clone(), None));
        moves.push(builder.dwell(
            MoveKind::Release,
            0,
            &m.grasp,
            resting.clone(),
            GripperCommand::Open,
            self.open_m,
            self.open_m - self.grip.width_m,
        ));
        let back = builder.straight(&m.grasp, &m.retreat, &resting).ok()?;
        moves.push(builder.timed(MoveKind::Retreat, 0, back, resting, None));
        Some(moves)
    }

    /// The move home from `m.retreat` with the part resting at `at`.
    fn home_from(&self, at: &Isometry3<f64>, m: &Moment) -> Option<Move> {
        let resting = MoveContext {
            part: PartState::Resting(*at),
            opening_m: self.open_m,
        };
        let home = self
            .builder
            .joint_move(&m.retreat, &self.cell.home, &resting)
            .ok()?;
        Some(
            self.builder
                .timed(MoveKind::Transit, 1, home, resting, None),
        )
    }
}

/// How a held part is put down from `q` (joints), with the part at `part_world`: into the
/// stable placement nearest in joint travel that the grip reaches without collision (planar
/// within 12 cm of the part, or leaning on the pin), with a straight place and retreat.
/// `None` when none works.
pub fn put_down(
    part: &PartPlan,
    cell: &CellModel,
    world: &CollisionWorld,
    q: &Joints,
    part_world: &Isometry3<f64>,
) -> Option<PutDown> {
    let hold = Hold::new(part, cell, world, q, part_world)?;
    let solid = &part.object.solid;
    let z = cell.fixtures.table_surface_z_m;
    let here = part_world.translation.vector;

    // Planar placements on the table around the part; pin placements leaning on the pin
    // (where the world has one) at its own spot.
    let pin = world.pin_xy_m();
    let spots = [
        (
            PlacementKind::Planar,
            &part.planar,
            OFFSETS_M
                .map(|[dx, dy]| [here.x + dx, here.y + dy])
                .to_vec(),
        ),
        (PlacementKind::Pin, &part.pin, pin.into_iter().collect()),
    ];
    let mut candidates = Vec::new();
    for (kind, placements, xys) in spots {
        for p in placements {
            let forward = (part_world * p.pose.inverse()).rotation * Vector3::x();
            let yaw0 = forward.y.atan2(forward.x);
            for &[x, y] in &xys {
                for k in 0..YAW_STEPS {
                    // 0, +30°, −30°, +60°, … about the present yaw.
                    let step = (k as f64 / 2.0).ceil() * std::f64::consts::TAU / YAW_STEPS as f64;
                    let yaw = yaw0 + if k % 2 == 0 { -step } else { step };
                    let at = PartPlan::world_pose(p, x, y, yaw, z);
                    if let Ok(m) = moment(cell, world, solid, &at, &hold.grip) {
                        let travel = (0..6).map(|j| (m.lift[j] - q[j]).abs()).fold(0.0, f64::max);
                        candidates.push((travel, (kind, p.id), at, m));
                    }
                }
            }
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
    candidates
        .into_iter()
        .find_map(|(_, (kind, placement), at, m)| {
            let mut moves = hold.place_at(&at, &m)?;
            moves.push(hold.home_from(&at, &m)?);
            Some(PutDown {
                motion: MotionPlan { moves },
                kind,
                placement,
                part_world: at,
            })
        })
}

/// The grasp the hand holds the part with: the part's precomputed grasp nearest to the
/// measured flange pose, moved to that pose exactly (its contacts and width stay).
fn measured_grip(
    part: &PartPlan,
    cell: &CellModel,
    flange_in_part: &Isometry3<f64>,
) -> Option<Grasp> {
    let nearest = part.grasps.iter().min_by(|a, b| {
        let gap = |g: &Grasp| {
            let d = g.flange_in_object(&cell.gripper).inverse() * flange_in_part;
            d.translation.vector.norm() + 0.05 * d.rotation.angle()
        };
        gap(a).total_cmp(&gap(b))
    })?;
    let tcp = flange_in_part * cell.gripper.tcp();
    Some(Grasp {
        center: tcp.translation.vector.into(),
        approach: tcp.rotation * Vector3::z(),
        jaw_axis: tcp.rotation * Vector3::y(),
        ..nearest.clone()
    })
}

/// The straight lift of the part by the lift distance from `q`, and the joints at its top.
fn lift_straight_up(
    cell: &CellModel,
    builder: &MoveBuilder<'_>,
    q: &Joints,
    carried: &MoveContext,
) -> Option<(Vec<Joints>, Joints)> {
    let flange = cell.robot.flange(q);
    let raised = Translation3::from(Vector3::z() * cell.params.lift_distance_m) * flange;
    let top = cell.kinematics.nearest(&raised, q)?;
    let path = builder.straight(q, &top, carried).ok()?;
    Some((path, top))
}
