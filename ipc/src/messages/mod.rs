//! The messages of the cell, one file per conversation. All are `#[repr(C)]` plain data of
//! fixed size; every field states its unit. Receivers call `validate()` before use.

mod cancel;
mod command;
mod link;
mod placement;
mod plan_event;
mod state;
mod task;
mod trajectory;

pub use cancel::{CancelAck, CancelRequest, TASK_NAME_CAPACITY};
pub use command::{CommandAck, ExecutorCommand};
pub use link::{LinkState, REFUSAL_KINDS, REFUSALS, refusal_summary};
pub use placement::{
    OBJECT_CAPACITY, PlacementRequest, RECOVERY_PLAN_IDS, REST_PLAN_IDS, TablePose,
};
pub use plan_event::{MAX_ALTERNATIVES, PlanEvent, RUNNERS_UP, comparison_text};
pub use state::{GRIPPER_ACTIVATION_FAILED, GRIPPER_NOT_ACTIVATED, JointState, LoopTiming};
pub use task::{TaskSubmission, TaskUpdate};
pub use trajectory::{
    SEGMENT_CAPACITY, SEGMENT_REPLACES_FLAG, SEGMENT_SETS_PART_POSE_FLAG, SegmentAck,
    TrajectorySegment, Waypoint, split_into_segments,
};

use iceoryx2::prelude::ZeroCopySend;

/// Number of arm joints in every joint array.
pub const JOINTS: usize = 6;

/// Capacity of arm-name fields (bytes).
pub const ARM_NAME_CAPACITY: usize = 32;

/// Capacity of human-readable reason fields (bytes).
pub const REASON_CAPACITY: usize = 160;

/// A rigid pose: translation and unit quaternion (x, y, z, w).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct Pose {
    pub translation_m: [f64; 3],
    pub rotation_xyzw: [f64; 4],
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        translation_m: [0.0; 3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };

    /// The pose of a rigid transform.
    pub fn from_isometry(iso: &nalgebra::Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        let q = iso.rotation.quaternion();
        Self {
            translation_m: [t.x, t.y, t.z],
            rotation_xyzw: [q.i, q.j, q.k, q.w],
        }
    }

    /// The rigid transform of this pose (the quaternion renormalised).
    pub fn to_isometry(&self) -> nalgebra::Isometry3<f64> {
        let [x, y, z] = self.translation_m;
        let [qx, qy, qz, qw] = self.rotation_xyzw;
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(x, y, z),
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(qw, qx, qy, qz)),
        )
    }

    /// Finite with a unit quaternion (within 1e-6).
    pub fn is_valid(&self) -> bool {
        let finite = self
            .translation_m
            .iter()
            .chain(&self.rotation_xyzw)
            .all(|v| v.is_finite());
        let norm2: f64 = self.rotation_xyzw.iter().map(|v| v * v).sum();
        finite && (norm2 - 1.0).abs() < 1e-6
    }
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// A received message that must not be used: which message, which field (and element),
/// and what is wrong with the value found there.
#[derive(Debug, Clone, PartialEq)]
pub struct MessageError {
    /// Message type.
    pub message: &'static str,
    /// Offending field.
    pub field: &'static str,
    /// The element of an array field (`positions_rad[1]`).
    pub index: Option<usize>,
    pub problem: MessageProblem,
}

/// What is wrong with one field's value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MessageProblem {
    #[error(transparent)]
    UnknownCode(#[from] crate::UnknownCode),
    #[error("length over capacity or not UTF-8")]
    NotText,
    #[error("is empty; {hint}")]
    Empty { hint: &'static str },
    #[error("{0} is not finite")]
    NotFinite(f64),
    #[error("{value} is outside [{min}, {max}]")]
    OutOfRange { value: f64, min: f64, max: f64 },
    #[error("{0} is not 0 or 1")]
    NotAFlag(u32),
    #[error("not a finite pose with a unit quaternion")]
    NotAPose,
}

impl std::fmt::Display for MessageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "invalid {}: {}", self.message, self.field)?;
        if let Some(i) = self.index {
            write!(f, "[{i}]")?;
        }
        write!(f, ": {}", self.problem)
    }
}

impl std::error::Error for MessageError {}

impl MessageError {
    pub(crate) fn new(message: &'static str, field: &'static str, problem: MessageProblem) -> Self {
        Self {
            message,
            field,
            index: None,
            problem,
        }
    }
}

/// Decodes a code field or names it in the error.
pub(crate) fn decode<T: TryFrom<u32, Error = crate::UnknownCode>>(
    message: &'static str,
    field: &'static str,
    code: u32,
) -> Result<T, MessageError> {
    T::try_from(code).map_err(|e| MessageError::new(message, field, e.into()))
}

/// Checks a text field decodes.
pub(crate) fn text<const N: usize>(
    message: &'static str,
    field: &'static str,
    value: &crate::FixedText<N>,
) -> Result<(), MessageError> {
    value
        .as_str()
        .map(|_| ())
        .ok_or_else(|| MessageError::new(message, field, MessageProblem::NotText))
}

/// Checks every value is finite.
pub(crate) fn finite(
    message: &'static str,
    field: &'static str,
    values: &[f64],
) -> Result<(), MessageError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(MessageError {
            index: Some(i),
            ..MessageError::new(message, field, MessageProblem::NotFinite(values[i]))
        }),
        None => Ok(()),
    }
}
