//! Is a completed plan's part at its goal? The executor reports where the part came to
//! rest (with physics, the measured pose); the task is done only within the cell's
//! `[tasks]` tolerances. And is a part the plan set down on the way still where it was
//! set when the arm comes back for it? [`super::stream`] asks both.

use cell_config::CellConfig;
use cell_ipc::{FailureReason, PlanEvent, PlanEventKind, Pose};

use super::events::{event, failed};
use super::execution::RestCheck;

/// How far from its goal a part may rest for its task to be done.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalTolerance {
    pub position_m: f64,
    pub angle_deg: f64,
}

impl GoalTolerance {
    /// Whether an error of `m` metres and `deg` degrees is within; NaN-safe: only errors
    /// known to be within are.
    pub fn holds(&self, m: f64, deg: f64) -> bool {
        m <= self.position_m && deg <= self.angle_deg
    }

    pub fn of_cell(config: &CellConfig) -> Self {
        Self {
            position_m: config.tasks.goal_tolerance_mm * 1e-3,
            angle_deg: config.tasks.goal_tolerance_deg,
        }
    }
}

/// The part's error at rest against its goal: position (m) and angle (degrees).
pub fn pose_error(goal: &Pose, rest: &Pose) -> (f64, f64) {
    let error = goal.to_isometry().inverse() * rest.to_isometry();
    (
        error.translation.vector.norm(),
        error.rotation.angle().to_degrees(),
    )
}

/// The terminal event of a plan whose motion completed with the part at `rest`: done
/// within `tolerance`, else failed `part_off_goal` with the error.
pub fn completion(
    request: &cell_ipc::PlacementRequest,
    goal: Pose,
    rest: Pose,
    tolerance: GoalTolerance,
) -> PlanEvent {
    let (m, deg) = pose_error(&goal, &rest);
    let event = PlanEvent {
        progress: 1.0,
        part_goal: goal,
        part_final: rest,
        ..event(request, PlanEventKind::Done)
    };
    if tolerance.holds(m, deg) {
        return event;
    }
    let text = format!(
        "the part came to rest {:.2} mm and {:.2}° from its goal (tolerance {:.2} mm, {:.2}°: [tasks] goal_tolerance_mm/_deg)",
        m * 1e3,
        deg,
        tolerance.position_m * 1e3,
        tolerance.angle_deg
    );
    PlanEvent {
        progress: 1.0,
        part_goal: goal,
        part_final: rest,
        ..failed(
            request,
            PlanEventKind::Failed,
            FailureReason::PartOffGoal,
            &text,
        )
    }
}

/// Why the part placed for regrasp `check.transfer` is off the pose the plan set it on,
/// with it at `rest`; `None` while it is within `tolerance`.
pub fn placed_part_off(check: &RestCheck, rest: &Pose, tolerance: GoalTolerance) -> Option<String> {
    let (m, deg) = pose_error(&check.pose, rest);
    if tolerance.holds(m, deg) {
        return None;
    }
    Some(format!(
        "regrasp {}: the part rests {:.2} mm and {:.2}° from the placement the plan set it on (tolerance {:.2} mm, {:.2}°): it slid or toppled; stopped before going back for it",
        check.transfer,
        m * 1e3,
        deg,
        tolerance.position_m * 1e3,
        tolerance.angle_deg
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_ipc::PlacementRequest;

    #[test]
    fn a_part_within_tolerance_is_done_and_one_beyond_fails_with_its_error() {
        let tol = GoalTolerance {
            position_m: 0.002,
            angle_deg: 2.0,
        };
        let request = PlacementRequest::default();
        let goal = Pose {
            translation_m: [0.5, 0.1, 0.0],
            ..Pose::IDENTITY
        };
        let near = Pose {
            translation_m: [0.5015, 0.1, 0.0],
            ..goal
        };
        let done = completion(&request, goal, near, tol);
        assert_eq!(done.kind, PlanEventKind::Done.code());
        assert_eq!(done.part_final, near);
        let far = Pose {
            translation_m: [0.5, 0.106, 0.0],
            ..goal
        };
        let off = completion(&request, goal, far, tol);
        assert_eq!(off.kind, PlanEventKind::Failed.code());
        assert_eq!(off.reason, FailureReason::PartOffGoal.code());
        assert_eq!(off.part_final, far);
        let text = off.text.as_str().unwrap();
        assert!(text.contains("6.00 mm"), "{text}");
        // A tilt alone fails too.
        let tilted = Pose::from_isometry(
            &(goal.to_isometry()
                * nalgebra::Isometry3::rotation(nalgebra::Vector3::x() * 3f64.to_radians())),
        );
        assert_eq!(
            completion(&request, goal, tilted, tol).reason,
            FailureReason::PartOffGoal.code()
        );
    }
}
