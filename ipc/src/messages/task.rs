//! `<root>/tasks`: a task handed to a running cell (`cell submit TASKS.toml`, the ROS 2
//! face's move action), served by the launcher that runs the tasks. The task joins the
//! same queue as the task file's; its updates (queued, the planner's events, retries, its
//! end) stream back on the request until it settles.

use iceoryx2::prelude::ZeroCopySend;

use super::{
    ARM_NAME_CAPACITY, MessageError, MessageProblem, OBJECT_CAPACITY, PlanEvent, REASON_CAPACITY,
    TASK_NAME_CAPACITY, decode, finite, text,
};
use crate::{FixedText, PlanEventKind, SupportMode, TaskStage};

/// One task, as a task file's `[[task]]` says it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::TaskSubmission.v1")]
pub struct TaskSubmission {
    pub name: FixedText<TASK_NAME_CAPACITY>,
    /// Empty: the cell's first arm.
    pub arm: FixedText<ARM_NAME_CAPACITY>,
    /// Built-in object name or a mesh path.
    pub object: FixedText<OBJECT_CAPACITY>,
    pub scale: f64,
    /// [x (m), y (m), yaw (rad), planar placement index], used when `has_from` is 1;
    /// 0: the part the arm's previous task left, where the world state has it.
    pub from: [f64; 4],
    pub to: [f64; 4],
    pub has_from: u32,
    /// `SupportMode` code.
    pub support: u32,
}

impl TaskSubmission {
    /// Checks texts, codes and numbers; the launcher still checks them as it checks a task
    /// file (ranges, the arm), and the planner the object.
    pub fn validate(&self) -> Result<SupportMode, MessageError> {
        const M: &str = "TaskSubmission";
        text(M, "name", &self.name)?;
        text(M, "arm", &self.arm)?;
        text(M, "object", &self.object)?;
        for (field, value, hint) in [
            ("name", &self.name.to_display(), "name the task"),
            (
                "object",
                &self.object.to_display(),
                "name a built-in object or a mesh path",
            ),
        ] {
            if value.is_empty() {
                return Err(MessageError::new(M, field, MessageProblem::Empty { hint }));
            }
        }
        finite(M, "scale", &[self.scale])?;
        finite(M, "from", &self.from)?;
        finite(M, "to", &self.to)?;
        if self.has_from > 1 {
            return Err(MessageError::new(
                M,
                "has_from",
                MessageProblem::NotAFlag(self.has_from),
            ));
        }
        decode(M, "support", self.support)
    }
}

/// One step of a submitted task.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::TaskUpdate.v1")]
pub struct TaskUpdate {
    /// `TaskStage` code.
    pub stage: u32,
    /// 1 when a settled task reached its goal within the cell's tolerances.
    pub success: u32,
    /// Times it has been run again after an abort.
    pub retries: u32,
    pub _reserved: u32,
    /// The planner's latest event of the task (its kind `Accepted` before there is one).
    pub event: PlanEvent,
    /// Why it was refused, or what the summary says of its end.
    pub text: FixedText<REASON_CAPACITY>,
}

impl TaskUpdate {
    pub fn new(stage: TaskStage, event: PlanEvent, text: &str) -> Self {
        Self {
            stage: stage.code(),
            success: 0,
            retries: 0,
            _reserved: 0,
            event,
            text: FixedText::truncated(text),
        }
    }

    /// A refusal of a submission, saying why.
    pub fn refused(why: &str) -> Self {
        Self::new(
            TaskStage::Refused,
            PlanEvent::new(0, PlanEventKind::Accepted),
            why,
        )
    }

    /// Checks codes, flags and the event; returns the stage.
    pub fn validate(&self) -> Result<TaskStage, MessageError> {
        const M: &str = "TaskUpdate";
        text(M, "text", &self.text)?;
        if self.success > 1 {
            return Err(MessageError::new(
                M,
                "success",
                MessageProblem::NotAFlag(self.success),
            ));
        }
        self.event.validate()?;
        decode(M, "stage", self.stage)
    }

    /// Whether no update follows this one.
    pub fn is_last(&self) -> bool {
        matches!(
            TaskStage::try_from(self.stage),
            Ok(TaskStage::Refused | TaskStage::Settled)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn submission() -> TaskSubmission {
        TaskSubmission {
            name: FixedText::new("lid flip").unwrap(),
            arm: FixedText::empty(),
            object: FixedText::new("1t1p").unwrap(),
            scale: 1.0,
            from: [0.45, -0.1, 0.0, 0.0],
            to: [0.5, 0.05, 0.5, 5.0],
            has_from: 1,
            support: SupportMode::Pin.code(),
        }
    }

    #[test]
    fn a_submission_checks_its_names_numbers_and_codes() {
        assert_eq!(submission().validate(), Ok(SupportMode::Pin));
        let cases = [
            (
                TaskSubmission {
                    name: FixedText::empty(),
                    ..submission()
                },
                "name: is empty",
            ),
            (
                TaskSubmission {
                    object: FixedText::empty(),
                    ..submission()
                },
                "object: is empty",
            ),
            (
                TaskSubmission {
                    to: [0.5, f64::NAN, 0.0, 1.0],
                    ..submission()
                },
                "to[1]: NaN is not finite",
            ),
            (
                TaskSubmission {
                    has_from: 2,
                    ..submission()
                },
                "has_from: 2 is not 0 or 1",
            ),
            (
                TaskSubmission {
                    support: 7,
                    ..submission()
                },
                "unknown support mode code 7",
            ),
        ];
        for (bad, says) in cases {
            let e = bad.validate().unwrap_err().to_string();
            assert!(e.contains(says), "{e} should say {says}");
        }
    }

    #[test]
    fn an_update_decodes_its_stage_and_knows_the_last() {
        let refused = TaskUpdate::refused("no such arm");
        assert_eq!(refused.validate(), Ok(TaskStage::Refused));
        assert!(refused.is_last());
        let queued = TaskUpdate::new(
            TaskStage::Queued,
            PlanEvent::new(3, PlanEventKind::Accepted),
            "",
        );
        assert!(!queued.is_last());
        let bad = TaskUpdate { stage: 9, ..queued };
        assert!(bad.validate().is_err());
        let bad = TaskUpdate {
            success: 3,
            ..queued
        };
        assert!(bad.validate().is_err());
    }
}
