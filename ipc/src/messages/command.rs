//! `cell/<arm>/command`: operator commands to an executor, each acknowledged.

use iceoryx2::prelude::ZeroCopySend;

use super::{MessageError, MessageProblem, decode, text};
use crate::{CommandKind, ExecutorMode, FixedText};

/// A command to one executor.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::ExecutorCommand.v1")]
pub struct ExecutorCommand {
    /// Chosen by the sender; echoed in the ack.
    pub sequence: u64,
    /// `CommandKind` code.
    pub kind: u32,
    pub _reserved: u32,
}

impl ExecutorCommand {
    pub fn new(sequence: u64, kind: CommandKind) -> Self {
        Self {
            sequence,
            kind: kind.code(),
            _reserved: 0,
        }
    }

    pub fn validate(&self) -> Result<CommandKind, MessageError> {
        decode("ExecutorCommand", "kind", self.kind)
    }
}

/// The executor's answer to a command.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::CommandAck.v1")]
pub struct CommandAck {
    pub sequence: u64,
    /// 1 when the command was taken, 0 when refused (see `text`).
    pub accepted: u32,
    /// `ExecutorMode` code after the command.
    pub mode: u32,
    pub text: FixedText<96>,
}

impl CommandAck {
    pub fn validate(&self) -> Result<ExecutorMode, MessageError> {
        const M: &str = "CommandAck";
        if self.accepted > 1 {
            return Err(MessageError::new(
                M,
                "accepted",
                MessageProblem::NotAFlag(self.accepted),
            ));
        }
        text(M, "text", &self.text)?;
        decode(M, "mode", self.mode)
    }
}
