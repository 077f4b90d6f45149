//! `cell/plan` responses: the stream of events of one request.

use iceoryx2::prelude::ZeroCopySend;

use super::{MessageError, MessageProblem, Pose, REASON_CAPACITY, decode, finite, text};
use crate::{FailureReason, FixedText, PlanEventKind};

/// One step in the life of a placement request.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::PlanEvent.v2")]
pub struct PlanEvent {
    /// The request this event belongs to.
    pub request_id: u64,
    /// `PlanEventKind` code.
    pub kind: u32,
    /// `FailureReason` code; `None` unless `kind` is failed or aborted.
    pub reason: u32,
    /// Intermediate placements in the sequence (set from `Planned` on).
    pub regrasps: u32,
    /// Trajectory segments of the plan (set from `Planned` on).
    pub segments: u32,
    /// Planning time (s).
    pub plan_time_s: f64,
    /// Planned motion duration (s).
    pub duration_s: f64,
    /// Fraction of the motion executed, 0 … 1.
    pub progress: f64,
    /// Where the part will rest at the goal (world), set from `Planned` on.
    pub part_goal: Pose,
    /// Where the part was when the plan completed (world), as the executor reported it in
    /// the state that showed the completion; set on `Done`. Judged here, not from a later
    /// state: the next plan may already have moved the next part.
    pub part_final: Pose,
    /// Human-readable detail (failure reason, what was executing).
    pub text: FixedText<REASON_CAPACITY>,
}

impl PlanEvent {
    /// An event of `kind` for `request_id` with everything else zero.
    pub fn new(request_id: u64, kind: PlanEventKind) -> Self {
        Self {
            request_id,
            kind: kind.code(),
            reason: FailureReason::None.code(),
            regrasps: 0,
            segments: 0,
            plan_time_s: 0.0,
            duration_s: 0.0,
            progress: 0.0,
            part_goal: Pose::IDENTITY,
            part_final: Pose::IDENTITY,
            text: FixedText::empty(),
        }
    }

    /// Checks codes and numbers; returns the decoded kind and reason.
    pub fn validate(&self) -> Result<(PlanEventKind, FailureReason), MessageError> {
        const M: &str = "PlanEvent";
        let kind = decode(M, "kind", self.kind)?;
        let reason = decode(M, "reason", self.reason)?;
        finite(
            M,
            "times",
            &[self.plan_time_s, self.duration_s, self.progress],
        )?;
        if !(0.0..=1.0).contains(&self.progress) {
            return Err(MessageError::new(
                M,
                "progress",
                MessageProblem::OutOfRange {
                    value: self.progress,
                    min: 0.0,
                    max: 1.0,
                },
            ));
        }
        for (field, pose) in [
            ("part_goal", &self.part_goal),
            ("part_final", &self.part_final),
        ] {
            if !pose.is_valid() {
                return Err(MessageError::new(M, field, MessageProblem::NotAPose));
            }
        }
        text(M, "text", &self.text)?;
        Ok((kind, reason))
    }
}
