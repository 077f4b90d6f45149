//! A part an aborted task left in the hand is put down: into the nearest planar placement
//! the grip reaches, then home, as a plan of the cell's own (plan ids from
//! `RECOVERY_PLAN_IDS`, no client's). The arm's worker looks for the spot
//! (`worker::Job::Recover`); [`put_down`] turns what it found into the execution
//! [`super::arm`] sends, with the operator's note.

use cell_ipc::{JointState, PlacementRequest, Pose};

use super::execution::{Execution, own_plan_payload};
use super::segments;
use crate::motion::PutDown;

/// The request of the put-down of the part `state` shows held by arm `arm`: one plan id
/// per executor tick, above any client's.
pub fn payload(arm: &str, state: &JointState) -> PlacementRequest {
    own_plan_payload(cell_ipc::RECOVERY_PLAN_IDS | state.tick, arm, state)
}

/// The put-down `down` (planned in `plan_ms`) for the recovery `payload`, to send to the
/// executor whose latest state is `state`, and the note that says where the part goes.
pub fn put_down(
    payload: PlacementRequest,
    down: &PutDown,
    plan_ms: f64,
    state: Option<JointState>,
) -> (Execution, String) {
    let (segments, _) = segments::to_segments(payload.request_id, &down.motion, None);
    let at = down.part_world.translation.vector;
    let text = format!(
        "recovery: putting the held `{}` down in {} placement {} at [{:.3}, {:.3}, {:.3}] m ({plan_ms:.1} ms to plan, {:.1} s of motion)",
        payload.object.to_display(),
        down.kind.name(),
        down.placement,
        at.x,
        at.y,
        at.z,
        down.motion.duration_s()
    );
    let mut exe = Execution::new(None, payload, segments, state);
    exe.part_goal = Pose::from_isometry(&down.part_world);
    (exe, text)
}
