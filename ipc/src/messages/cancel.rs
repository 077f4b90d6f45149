//! `<root>/cancel`: an operator's cancellation of one task of the running cell (`cell
//! cancel TASK`), served by the launcher that runs the tasks. A queued task is dropped; a
//! running one is given up, and the planner stops its arm on its path (it sees the task's
//! request closed on the plan service).

use iceoryx2::prelude::ZeroCopySend;

use super::{MessageError, MessageProblem, REASON_CAPACITY, decode, text};
use crate::{CancelOutcome, FixedText};

/// Capacity of a task name (bytes).
pub const TASK_NAME_CAPACITY: usize = 64;

/// Cancel the first unfinished task of this name.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::CancelRequest.v1")]
pub struct CancelRequest {
    pub task: FixedText<TASK_NAME_CAPACITY>,
}

impl CancelRequest {
    /// Checks the name; returns it.
    pub fn validate(&self) -> Result<&str, MessageError> {
        const M: &str = "CancelRequest";
        text(M, "task", &self.task)?;
        match self.task.to_display() {
            "" => Err(MessageError::new(
                M,
                "task",
                MessageProblem::Empty {
                    hint: "name the task as the task list does",
                },
            )),
            name => Ok(name),
        }
    }
}

/// What became of a cancelled task.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::CancelAck.v1")]
pub struct CancelAck {
    /// `CancelOutcome` code.
    pub outcome: u32,
    pub _reserved: u32,
    pub text: FixedText<REASON_CAPACITY>,
}

impl CancelAck {
    pub fn new(outcome: CancelOutcome, text: &str) -> Self {
        Self {
            outcome: outcome.code(),
            _reserved: 0,
            text: FixedText::truncated(text),
        }
    }

    pub fn validate(&self) -> Result<CancelOutcome, MessageError> {
        const M: &str = "CancelAck";
        text(M, "text", &self.text)?;
        decode(M, "outcome", self.outcome)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cancel_names_a_task_and_its_answer_decodes() {
        let request = CancelRequest {
            task: FixedText::new("lid flip").unwrap(),
        };
        assert_eq!(request.validate(), Ok("lid flip"));
        let empty = CancelRequest {
            task: FixedText::empty(),
        };
        assert!(empty.validate().unwrap_err().to_string().contains("empty"));
        let ack = CancelAck::new(CancelOutcome::Dequeued, "removed");
        assert_eq!(ack.validate(), Ok(CancelOutcome::Dequeued));
        let bad = CancelAck { outcome: 9, ..ack };
        assert!(bad.validate().is_err());
    }
}
