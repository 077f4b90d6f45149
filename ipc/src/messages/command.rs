//! `cell/<arm>/command`: operator commands to an executor, each acknowledged.

use iceoryx2::prelude::ZeroCopySend;

use super::{MessageError, MessageProblem, decode, text};
use crate::{CommandKind, CommandOrigin, ExecutorMode, FixedText};

/// A command to one executor.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::ExecutorCommand.v3")]
pub struct ExecutorCommand {
    /// Chosen by the sender; echoed in the ack.
    pub sequence: u64,
    /// `CommandKind` code.
    pub kind: u32,
    /// `CommandOrigin` code.
    pub origin: u32,
    /// The speed override of a `Speed` command (0 … 1); 0 for every other kind.
    pub speed_fraction: f64,
}

impl ExecutorCommand {
    /// An operator's command.
    pub fn new(sequence: u64, kind: CommandKind) -> Self {
        Self {
            sequence,
            kind: kind.code(),
            origin: CommandOrigin::Operator.code(),
            speed_fraction: 0.0,
        }
    }

    /// A command the cell's own software sends (planner, launcher, bridge).
    pub fn from_cell(sequence: u64, kind: CommandKind) -> Self {
        Self {
            origin: CommandOrigin::Cell.code(),
            ..Self::new(sequence, kind)
        }
    }

    /// A speed override of `fraction` (0 … 1) of the planned speed.
    pub fn speed(sequence: u64, fraction: f64) -> Self {
        Self {
            speed_fraction: fraction,
            ..Self::new(sequence, CommandKind::Speed)
        }
    }

    pub fn validate(&self) -> Result<CommandKind, MessageError> {
        const M: &str = "ExecutorCommand";
        let kind = decode(M, "kind", self.kind)?;
        decode::<CommandOrigin>(M, "origin", self.origin)?;
        let f = self.speed_fraction;
        let problem = if !f.is_finite() {
            Some(MessageProblem::NotFinite(f))
        } else if kind == CommandKind::Speed && !(0.0..=1.0).contains(&f) {
            Some(MessageProblem::OutOfRange {
                value: f,
                min: 0.0,
                max: 1.0,
            })
        } else if kind != CommandKind::Speed && f != 0.0 {
            Some(MessageProblem::OutOfRange {
                value: f,
                min: 0.0,
                max: 0.0,
            })
        } else {
            None
        };
        match problem {
            Some(problem) => Err(MessageError::new(M, "speed_fraction", problem)),
            None => Ok(kind),
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_speed_is_a_fraction_and_other_commands_carry_none() {
        assert_eq!(
            ExecutorCommand::speed(1, 0.3).validate(),
            Ok(CommandKind::Speed)
        );
        assert_eq!(
            ExecutorCommand::speed(1, 0.0).validate(),
            Ok(CommandKind::Speed)
        );
        for bad in [1.01, -0.1, f64::NAN, f64::INFINITY] {
            let e = ExecutorCommand::speed(1, bad).validate().unwrap_err();
            assert!(e.to_string().contains("speed_fraction"), "{e}");
        }
        let mut stop = ExecutorCommand::new(1, CommandKind::Stop);
        assert_eq!(stop.validate(), Ok(CommandKind::Stop));
        stop.speed_fraction = 0.5;
        assert!(stop.validate().is_err(), "a stop with a speed");
        let mut odd = ExecutorCommand::from_cell(1, CommandKind::Stop);
        assert_eq!(odd.validate(), Ok(CommandKind::Stop));
        odd.origin = 7;
        assert!(odd.validate().unwrap_err().to_string().contains("origin"));
    }
}
