//! `cell/plan` requests: move a part from one table pose to another.

use iceoryx2::prelude::ZeroCopySend;

use super::{ARM_NAME_CAPACITY, MessageError, MessageProblem, decode, finite, text};
use crate::{FixedText, StartFrom, SupportMode};

/// Plan ids with this bit are the cell's own plans (a held part put down after an abort);
/// the planner refuses client requests whose id has it.
pub const RECOVERY_PLAN_IDS: u64 = 1 << 62;

/// Of the cell's own plans, those with this bit too bring a plan that cannot go on (its
/// task cancelled, or its rest unplannable) to rest on its own path, replacing it.
pub const REST_PLAN_IDS: u64 = 1 << 61;

/// Capacity of the object field: a built-in name or a mesh path (bytes).
pub const OBJECT_CAPACITY: usize = 256;

/// A part resting on the table: position, yaw about the vertical and which of the object's
/// planar placements it rests in.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
pub struct TablePose {
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
    /// Index into the object's planar placements (as `planner placements` lists them).
    pub placement_id: u32,
    pub _reserved: u32,
}

/// A placement request, sent by a client to the planner.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::PlacementRequest.v2")]
pub struct PlacementRequest {
    /// Chosen by the client; echoed in every `PlanEvent` of this request.
    pub request_id: u64,
    /// Which arm executes it.
    pub arm: FixedText<ARM_NAME_CAPACITY>,
    /// Built-in object name (`l`, `1t1p`, …) or a path to an STL/OBJ mesh.
    pub object: FixedText<OBJECT_CAPACITY>,
    /// Object scale (1.0 = 100 %).
    pub object_scale: f64,
    pub start: TablePose,
    pub goal: TablePose,
    /// `SupportMode` code.
    pub support: u32,
    /// `StartFrom` code: the `start` pose, or wherever the world state has the arm's part.
    pub start_from: u32,
}

impl PlacementRequest {
    /// Checks codes, texts and numbers; the planner still checks the object and arm exist.
    pub fn validate(&self) -> Result<SupportMode, MessageError> {
        const M: &str = "PlacementRequest";
        text(M, "arm", &self.arm)?;
        text(M, "object", &self.object)?;
        if self.object.as_str().is_some_and(str::is_empty) {
            return Err(MessageError::new(
                M,
                "object",
                MessageProblem::Empty {
                    hint: "name a built-in object or a mesh file",
                },
            ));
        }
        if !(self.object_scale.is_finite() && (0.1..=10.0).contains(&self.object_scale)) {
            return Err(MessageError::new(
                M,
                "object_scale",
                MessageProblem::OutOfRange {
                    value: self.object_scale,
                    min: 0.1,
                    max: 10.0,
                },
            ));
        }
        for (name, pose) in [("start", &self.start), ("goal", &self.goal)] {
            finite(M, name, &[pose.x_m, pose.y_m, pose.yaw_rad])?;
        }
        decode::<StartFrom>(M, "start_from", self.start_from)?;
        decode(M, "support", self.support)
    }

    /// Whether the part starts where the world state has it rather than at `start`.
    pub fn starts_from_world(&self) -> bool {
        self.start_from == StartFrom::World.code()
    }
}

impl Default for PlacementRequest {
    fn default() -> Self {
        Self {
            request_id: 0,
            arm: FixedText::empty(),
            object: FixedText::empty(),
            object_scale: 1.0,
            start: TablePose::default(),
            goal: TablePose::default(),
            support: SupportMode::Mixed.code(),
            start_from: StartFrom::Request.code(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request() -> PlacementRequest {
        PlacementRequest {
            arm: FixedText::new("arm1").unwrap(),
            object: FixedText::new("l").unwrap(),
            ..PlacementRequest::default()
        }
    }

    #[test]
    fn a_valid_request_decodes_its_support_mode() {
        assert_eq!(request().validate(), Ok(SupportMode::Mixed));
    }

    #[test]
    fn bad_fields_are_named_with_the_values_found() {
        let mut r = request();
        r.support = 7;
        let e = r.validate().unwrap_err();
        assert_eq!((e.field, e.index), ("support", None));
        assert!(
            matches!(e.problem, MessageProblem::UnknownCode(c) if c.code == 7),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "invalid PlacementRequest: support: unknown support mode code 7"
        );

        let mut r = request();
        r.goal.yaw_rad = f64::INFINITY;
        let e = r.validate().unwrap_err();
        assert_eq!((e.field, e.index), ("goal", Some(2)));
        assert_eq!(e.problem, MessageProblem::NotFinite(f64::INFINITY));
        assert_eq!(
            e.to_string(),
            "invalid PlacementRequest: goal[2]: inf is not finite"
        );

        let mut r = request();
        r.object = FixedText::empty();
        let e = r.validate().unwrap_err();
        assert_eq!(e.field, "object");
        assert!(matches!(e.problem, MessageProblem::Empty { .. }), "{e}");

        let mut r = request();
        r.object_scale = 0.0;
        let e = r.validate().unwrap_err();
        assert_eq!(e.field, "object_scale");
        assert_eq!(
            e.problem,
            MessageProblem::OutOfRange {
                value: 0.0,
                min: 0.1,
                max: 10.0
            }
        );
    }
}
