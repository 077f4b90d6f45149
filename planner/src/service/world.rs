//! Where an arm's part is, as its executor's state has it (the physics' measured pose, or
//! the exact hand's), and the start of a request that moves it from there.

use cell_ipc::{JointState, PartStatus, PlacementRequest};

use crate::graph::{PartPlan, RestFit};
use crate::placement::PlacementKind;
use crate::plan::TablePose;

/// How far from lying flat in one of its planar placements a part may rest for a task to
/// start from it: the grasps are planned on the placement, and the hand's clearance
/// (`GRASP_CLEARANCE_M`, 5 mm a side) takes up the rest.
pub const REST_TILT_RAD: f64 = 0.05;
pub const REST_HEIGHT_M: f64 = 0.004;
/// How far a leaning part's placement frame may be from the pin's axis (m).
pub const REST_PIN_OFFSET_M: f64 = 0.004;

/// Why a request without a start cannot start from the world state.
#[derive(Debug, Clone, PartialEq)]
pub enum NoStart {
    /// Still moving: worth waiting for.
    Moving,
    /// In the hand: the plan starts from the grip ([`crate::plan::RequestPlanner::plan_held`]).
    Held,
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

/// The pose request `r` (which names no start of its own) starts from: where the arm's
/// part rests now, in the planar placement of `part` it lies in or the pin placement it
/// leans in (at the pin of `pin_xy`). `Held` for a part in the hand; refused when the
/// scene has no part, another one than `r` names, or one resting in none of its
/// placements (tipped over).
pub fn world_start(
    state: &JointState,
    r: &PlacementRequest,
    part: &PartPlan,
    surface_z: f64,
    pin_xy: Option<[f64; 2]>,
) -> Result<(TablePose, PlacementKind), NoStart> {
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
        Ok(PartStatus::Held) => return Err(NoStart::Held),
        _ => {}
    }
    let pose = state.part_pose.to_isometry();
    let rests = |fit: &RestFit| {
        fit.tilt_rad <= REST_TILT_RAD
            && fit.height_error_m.abs() <= REST_HEIGHT_M
            && fit.pin_offset_m <= REST_PIN_OFFSET_M
    };
    let planar = part.nearest_planar(&pose, surface_z);
    let pin = pin_xy.and_then(|xy| part.nearest_pin(&pose, surface_z, xy));
    let found = [(planar, PlacementKind::Planar), (pin, PlacementKind::Pin)]
        .into_iter()
        .find_map(|(fit, kind)| Some((fit.filter(rests)?, kind)));
    let Some((fit, kind)) = found else {
        let at = pose.translation.vector;
        let nearest = match planar {
            Some(fit) => format!(
                "nearest: planar placement {}, tilted {:.1}° and {:.1} mm off the table",
                fit.placement,
                fit.tilt_rad.to_degrees(),
                fit.height_error_m * 1e3
            ),
            None => format!("`{object}` has no planar placements"),
        };
        return Err(NoStart::Refused(format!(
            "arm `{arm}`'s part rests at [{:.3}, {:.3}, {:.3}] m in none of its planar or pin placements ({nearest}; a start needs within {:.1}° and {:.1} mm): tipped over, it needs a task with `from` after an operator puts it down",
            at.x,
            at.y,
            at.z,
            REST_TILT_RAD.to_degrees(),
            REST_HEIGHT_M * 1e3
        )));
    };
    // A lean is planned at the pin's own spot: the fit's small offset from it is the
    // slack the hand's clearance takes up, as it does the tilt.
    let [x_m, y_m] = match (kind, pin_xy) {
        (PlacementKind::Pin, Some(xy)) => xy,
        _ => [fit.x_m, fit.y_m],
    };
    Ok((
        TablePose {
            x_m,
            y_m,
            yaw_rad: fit.yaw_rad,
            placement: fit.placement,
        },
        kind,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_ipc::{FixedText, Pose, StartFrom};

    /// Arm `arm1`'s state with `l` resting at `pose`, and a task that moves it from there.
    fn resting_at(pose: &nalgebra::Isometry3<f64>) -> (JointState, PlacementRequest) {
        let state = JointState {
            part_status: PartStatus::Resting.code(),
            part_object: FixedText::truncated("l"),
            part_scale: 1.0,
            part_pose: Pose::from_isometry(pose),
            ..JointState::default()
        };
        let request = PlacementRequest {
            arm: FixedText::truncated("arm1"),
            object: FixedText::truncated("l"),
            start_from: StartFrom::World.code(),
            ..PlacementRequest::default()
        };
        (state, request)
    }

    #[test]
    fn a_part_leaning_on_the_pin_starts_a_task_from_its_pin_placement() {
        let (part, cell) = crate::plan::test_cell("l");
        let pin = cell.world.pin_xy_m().expect("the default cell has a pin");
        let z = cell.fixtures.table_surface_z_m;
        assert!(!part.pin.is_empty());
        for p in &part.pin {
            // Leaning at the pin, 2 mm off its axis (what settling leaves): still a start.
            let at = PartPlan::world_pose(p, pin[0] + 0.002, pin[1], 0.7, z);
            let (state, request) = resting_at(&at);
            let (start, kind) =
                world_start(&state, &request, &part, z, Some(pin)).expect("a start");
            assert_eq!((kind, start.placement), (PlacementKind::Pin, p.id));
            assert_eq!([start.x_m, start.y_m], pin);
            assert!((start.yaw_rad - 0.7).abs() < 1e-9, "{start:?}");
            // Without a pin in the cell the same pose fits nothing.
            let refused = world_start(&state, &request, &part, z, None).unwrap_err();
            assert!(
                matches!(&refused, NoStart::Refused(t) if t.contains("in none of its planar or pin placements")),
                "{refused:?}"
            );
        }
        // Flat on the table it is a planar start, as before.
        let flat = PartPlan::world_pose(&part.planar[1], 0.5, 0.1, -0.4, z);
        let (state, request) = resting_at(&flat);
        let (start, kind) = world_start(&state, &request, &part, z, Some(pin)).expect("a start");
        assert_eq!((kind, start.placement), (PlacementKind::Planar, 1));
        assert!((start.x_m - 0.5).abs() < 1e-9 && (start.y_m - 0.1).abs() < 1e-9);
    }
}
