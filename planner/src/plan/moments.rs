//! IK and collision at a pick-up or place-down moment: the grasp pose, the retreat along
//! the approach axis, and the lift above the placement.

use nalgebra::{Isometry3, Translation3, Vector3};

use super::CellModel;
use crate::collision::{CollisionWorld, Hit, Situation, SolidShape};
use crate::graph::{GRASP_CLEARANCE_M, Moment};
use crate::grasp::Grasp;
use crate::motion::{LineFailure, MoveBuilder};

/// IK step of the search's straight-line continuity check (m).
const LINE_CHECK_STEP_M: f64 = 0.01;

/// Why a moment is infeasible.
#[derive(Debug, Clone, PartialEq)]
pub enum MomentFailure {
    /// No IK solution within the joint limits for this pose.
    Unreachable(&'static str),
    Collision(&'static str, Hit),
    /// The straight approach or lift line is impossible.
    Line(&'static str, LineFailure),
}

/// Flange poses (world) of a moment: retreat, grasp, lift.
pub fn moment_flanges(
    cell: &CellModel,
    part_world: &Isometry3<f64>,
    grasp: &Grasp,
) -> [Isometry3<f64>; 3] {
    let flange = part_world * grasp.flange_in_object(&cell.gripper);
    let approach = part_world.rotation * grasp.approach;
    let retreat = Translation3::from(-approach * cell.params.approach_distance_m) * flange;
    let lift = Translation3::from(Vector3::z() * cell.params.lift_distance_m) * flange;
    [retreat, flange, lift]
}

/// The moment of `grasp` on the part resting at `part_world`, checked against `world`.
pub fn moment(
    cell: &CellModel,
    world: &CollisionWorld,
    solid: &SolidShape,
    part_world: &Isometry3<f64>,
    grasp: &Grasp,
) -> Result<Moment, MomentFailure> {
    let [retreat_f, grasp_f, lift_f] = moment_flanges(cell, part_world, grasp);
    let base_inv = cell.base.inverse();
    let q_grasp = cell
        .kinematics
        .nearest(&(base_inv * grasp_f), &cell.home)
        .ok_or(MomentFailure::Unreachable("grasp"))?;
    let q_retreat = cell
        .kinematics
        .nearest(&(base_inv * retreat_f), &q_grasp)
        .ok_or(MomentFailure::Unreachable("retreat"))?;
    let q_lift = cell
        .kinematics
        .nearest(&(base_inv * lift_f), &q_grasp)
        .ok_or(MomentFailure::Unreachable("lift"))?;

    let open = grasp.width_m + 2.0 * GRASP_CLEARANCE_M;
    let lifted = Translation3::from(Vector3::z() * cell.params.lift_distance_m) * part_world;
    // (moment, joints, part resting at, part carried at)
    let checks = [
        ("retreat", &q_retreat, Some(*part_world), None),
        ("grasp", &q_grasp, None, Some(*part_world)),
        ("lift", &q_lift, None, Some(lifted)),
    ];
    for (what, q, resting, carried) in checks {
        let links = cell.links_in_world(q);
        let situation = Situation {
            links: &links,
            flange: *links.get(cell.robot.flange_link()),
            opening_m: if carried.is_some() {
                grasp.width_m
            } else {
                open
            },
            resting: resting.map(|p| (solid, p)),
            carried: carried.map(|p| (solid, p)),
        };
        if let Some(hit) = world.check(&cell.robot, &situation) {
            return Err(MomentFailure::Collision(what, hit));
        }
    }
    // The straight lines between the three poses must stay on one IK branch. This coarse
    // check is cheap; motion generation re-checks them finely, with collisions.
    let builder = MoveBuilder::new(solid, cell, world);
    builder
        .straight_ik(&q_retreat, &q_grasp, LINE_CHECK_STEP_M)
        .map_err(|e| MomentFailure::Line("approach", e))?;
    builder
        .straight_ik(&q_grasp, &q_lift, LINE_CHECK_STEP_M)
        .map_err(|e| MomentFailure::Line("lift", e))?;
    Ok(Moment {
        retreat: q_retreat,
        grasp: q_grasp,
        lift: q_lift,
    })
}
