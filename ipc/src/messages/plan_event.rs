//! `cell/plan` responses: the stream of events of one request.

use iceoryx2::prelude::ZeroCopySend;

use super::{MessageError, MessageProblem, Pose, REASON_CAPACITY, decode, finite, text};
use crate::{FailureReason, FixedText, PlanEventKind};

/// How many runners-up a `Planned` event carries the cost of.
pub const RUNNERS_UP: usize = 3;

/// The most plans a request may compare (`planner.alternatives`, `planner plan
/// --alternatives`).
pub const MAX_ALTERNATIVES: u32 = 10;

/// One step in the life of a placement request.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::PlanEvent.v3")]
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
    /// Planned motion duration (s): the chosen plan's cost.
    pub duration_s: f64,
    /// How many distinct plans the planner compared by cost (`planner.alternatives`; 1
    /// when it took the first found), set from `Planned` on.
    pub alternatives: u32,
    /// The runners-up's motion durations (s), cheapest first: the first
    /// `min(alternatives − 1, RUNNERS_UP)` entries are set, the rest zero.
    pub runner_up_s: [f64; RUNNERS_UP],
    /// 1 when the plan begins with a place: the hand held the part when it was planned
    /// (from `Planned` on); 0 otherwise.
    pub from_hand: u32,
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
            alternatives: 0,
            runner_up_s: [0.0; RUNNERS_UP],
            from_hand: 0,
            progress: 0.0,
            part_goal: Pose::IDENTITY,
            part_final: Pose::IDENTITY,
            text: FixedText::empty(),
        }
    }

    /// Where the part came to rest against where it was to (`part_final` against
    /// `part_goal`): (m, degrees).
    pub fn pose_error(&self) -> (f64, f64) {
        let error = self.part_goal.to_isometry().inverse() * self.part_final.to_isometry();
        (
            error.translation.vector.norm(),
            error.rotation.angle().to_degrees(),
        )
    }

    /// The runners-up's costs this event carries (empty unless it compared plans).
    pub fn runners_up(&self) -> &[f64] {
        let n = (self.alternatives.saturating_sub(1) as usize).min(RUNNERS_UP);
        &self.runner_up_s[..n]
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
        finite(M, "runner_up_s", &self.runner_up_s)?;
        if let Some(&bad) = self.runner_up_s.iter().find(|v| **v < 0.0) {
            return Err(MessageError::new(
                M,
                "runner_up_s",
                MessageProblem::OutOfRange {
                    value: bad,
                    min: 0.0,
                    max: f64::MAX,
                },
            ));
        }
        if self.alternatives > MAX_ALTERNATIVES {
            return Err(MessageError::new(
                M,
                "alternatives",
                MessageProblem::OutOfRange {
                    value: f64::from(self.alternatives),
                    min: 0.0,
                    max: f64::from(MAX_ALTERNATIVES),
                },
            ));
        }
        if self.from_hand > 1 {
            return Err(MessageError::new(
                M,
                "from_hand",
                MessageProblem::OutOfRange {
                    value: f64::from(self.from_hand),
                    min: 0.0,
                    max: 1.0,
                },
            ));
        }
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

/// ", the cheapest of 3 plans (runners-up 12.95 s, 14.10 s)": `plans` compared, and the
/// motion durations of those not chosen that are known (the first few); nothing when only
/// one plan was made.
pub fn comparison_text(plans: usize, runners_up: &[f64]) -> String {
    if plans < 2 {
        return String::new();
    }
    let mut others: Vec<String> = runners_up.iter().map(|c| format!("{c:.2} s")).collect();
    if runners_up.len() + 1 < plans {
        others.push("…".to_string());
    }
    format!(
        ", the cheapest of {plans} plans (runners-up {})",
        others.join(", ")
    )
}
