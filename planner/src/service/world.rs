//! Where an arm's part is, as its executor's state has it (the physics' measured pose, or
//! the exact hand's), and the start of a request that moves it from there.

use cell_ipc::{JointState, PartStatus, PlacementRequest};

use crate::graph::PartPlan;
use crate::plan::TablePose;

/// How far from lying flat in one of its planar placements a part may rest for a task to
/// start from it: the grasps are planned on the placement, and the hand's clearance
/// (`GRASP_CLEARANCE_M`, 5 mm a side) takes up the rest.
pub const REST_TILT_RAD: f64 = 0.05;
pub const REST_HEIGHT_M: f64 = 0.004;

/// Why a request without a start cannot start from the world state.
#[derive(Debug, Clone, PartialEq)]
pub enum NoStart {
    /// Still moving: worth waiting for.
    Moving,
    /// Anything else, in words for the operator.
    Refused(String),
}

/// The part the state says is in the arm's scene, as a task names it: (object, scale).
pub fn scene_part(state: &JointState) -> Option<(&str, f64)> {
    match PartStatus::try_from(state.part_status) {
        Ok(PartStatus::Absent) | Err(_) => None,
        Ok(_) => Some((state.part_object.to_display(), state.part_scale)),
    }
}

/// The table pose request `r` (which names no start of its own) starts from: where the
/// arm's part rests now, in the planar placement of `part` it lies in. Refused when the
/// scene has no part, another one than `r` names, a held one, or one resting in none of
/// its planar placements (on the pin, or tipped over).
pub fn world_start(
    state: &JointState,
    r: &PlacementRequest,
    part: &PartPlan,
    surface_z: f64,
) -> Result<TablePose, NoStart> {
    let arm = r.arm.to_display();
    let named = r.object.to_display();
    let Some((object, scale)) = scene_part(state) else {
        return Err(NoStart::Refused(format!(
            "arm `{arm}` has no part in its scene: a task without `from` moves the part an earlier task left; give this one a `from`"
        )));
    };
    if object != named || (scale - r.object_scale).abs() > 1e-9 {
        return Err(NoStart::Refused(format!(
            "arm `{arm}`'s part is `{object}` at scale {scale}, not `{named}` at scale {}: a task without `from` moves the part that is there",
            r.object_scale
        )));
    }
    match PartStatus::try_from(state.part_status) {
        Ok(PartStatus::Moving) => return Err(NoStart::Moving),
        Ok(PartStatus::Held) => {
            return Err(NoStart::Refused(format!(
                "arm `{arm}` holds its part: it has to be put down before a task can start from it"
            )));
        }
        _ => {}
    }
    let pose = state.part_pose.to_isometry();
    let Some(fit) = part.nearest_planar(&pose, surface_z) else {
        return Err(NoStart::Refused(format!(
            "`{object}` has no planar placements"
        )));
    };
    if fit.tilt_rad > REST_TILT_RAD || fit.height_error_m.abs() > REST_HEIGHT_M {
        let at = pose.translation.vector;
        return Err(NoStart::Refused(format!(
            "arm `{arm}`'s part rests at [{:.3}, {:.3}, {:.3}] m in none of its planar placements (nearest: placement {}, tilted {:.1}° and {:.1} mm off the table; a start needs within {:.1}° and {:.1} mm): on the pin or tipped over, it needs a task with `from` after an operator puts it down",
            at.x,
            at.y,
            at.z,
            fit.placement,
            fit.tilt_rad.to_degrees(),
            fit.height_error_m * 1e3,
            REST_TILT_RAD.to_degrees(),
            REST_HEIGHT_M * 1e3
        )));
    }
    Ok(TablePose {
        x_m: fit.x_m,
        y_m: fit.y_m,
        yaw_rad: fit.yaw_rad,
        placement: fit.placement,
    })
}
