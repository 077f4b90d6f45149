//! `cell/<arm>/trajectory`: joint-space segments from the planner, answered by acks.

use iceoryx2::prelude::ZeroCopySend;

use super::placement::OBJECT_CAPACITY;
use super::{JOINTS, MessageError, Pose, REASON_CAPACITY, decode, text};
use crate::{AckStatus, FixedText, RejectReason};

/// Largest number of waypoints in one segment.
pub const SEGMENT_CAPACITY: usize = 256;

/// One knot of a joint trajectory; the executor interpolates between knots with cubic
/// Hermite polynomials on positions and velocities.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
pub struct Waypoint {
    /// Time from the start of the segment (s); strictly increasing within a segment.
    pub time_from_start_s: f64,
    pub positions_rad: [f64; JOINTS],
    pub velocities_rad_s: [f64; JOINTS],
    /// `GripperCommand` code, applied when this waypoint is reached.
    pub gripper: u32,
    pub _reserved: u32,
    /// Target jaw opening for `Open`, expected part width for `Close` (m).
    pub gripper_width_m: f64,
}

/// Flag: `part_pose`, `object` and `object_scale` say which part rests where when this
/// segment starts (the simulated cell puts that part in its world there).
pub const SEGMENT_SETS_PART_POSE_FLAG: u32 = 1;

/// Flag: this segment, the first of a new plan, replaces plan `replaces_plan_id` from
/// `replace_at_s` on that plan's clock (trajectory time since its first segment began):
/// there the arm leaves the running motion and follows this one, which must start at the
/// running motion's position and velocity at that time.
pub const SEGMENT_REPLACES_FLAG: u32 = 2;

/// A piece of a plan's motion.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::TrajectorySegment.v3")]
pub struct TrajectorySegment {
    /// The placement request this motion serves.
    pub plan_id: u64,
    /// Position of this segment in the plan, from 0.
    pub segment_index: u32,
    /// Number of segments in the plan; this is the last when `segment_index + 1 == segment_count`.
    pub segment_count: u32,
    /// Used entries of `waypoints`.
    pub waypoint_count: u32,
    /// Bit set of `SEGMENT_*` flags.
    pub flags: u32,
    /// Where the part rests at the segment start (world frame), when flagged.
    pub part_pose: Pose,
    /// The part, when flagged: a built-in name or a mesh path, as the request named it.
    pub object: FixedText<OBJECT_CAPACITY>,
    /// Its scale (1.0 = 100 %), when flagged.
    pub object_scale: f64,
    /// With [`SEGMENT_REPLACES_FLAG`]: the plan replaced and from when on its clock (s);
    /// 0 otherwise.
    pub replaces_plan_id: u64,
    pub replace_at_s: f64,
    pub waypoints: [Waypoint; SEGMENT_CAPACITY],
}

impl Default for TrajectorySegment {
    fn default() -> Self {
        Self {
            plan_id: 0,
            segment_index: 0,
            segment_count: 1,
            waypoint_count: 0,
            flags: 0,
            part_pose: Pose::IDENTITY,
            object: FixedText::empty(),
            object_scale: 1.0,
            replaces_plan_id: 0,
            replace_at_s: 0.0,
            waypoints: [Waypoint::default(); SEGMENT_CAPACITY],
        }
    }
}

impl TrajectorySegment {
    /// The used waypoints; clamps a corrupt count instead of reading past the array. The
    /// executor checks everything else (`cell_controller::trajectory::check_segment`).
    pub fn waypoints(&self) -> &[Waypoint] {
        &self.waypoints[..(self.waypoint_count as usize).min(SEGMENT_CAPACITY)]
    }
}

/// `waypoints` (timed from the motion's start) as the segments of plan `plan_id`: the
/// `k`-th holds `length(k)` waypoints at most (the split ends where it says `None` or the
/// waypoints do), each starts at the waypoint the one before ends on and is timed from its
/// own first waypoint, and every one knows how many there are.
pub fn split_into_segments(
    plan_id: u64,
    waypoints: &[Waypoint],
    mut length: impl FnMut(usize) -> Option<usize>,
) -> Vec<Box<TrajectorySegment>> {
    let mut out: Vec<Box<TrajectorySegment>> = Vec::new();
    let mut start = 0;
    while let Some(len) = length(out.len()) {
        // Two at least: a segment that ended where it began would never get further.
        let end = (start + len.clamp(2, SEGMENT_CAPACITY)).min(waypoints.len());
        let chunk = &waypoints[start..end];
        let t0 = chunk[0].time_from_start_s;
        let mut segment = Box::new(TrajectorySegment {
            plan_id,
            segment_index: out.len() as u32,
            waypoint_count: chunk.len() as u32,
            ..TrajectorySegment::default()
        });
        for (k, w) in chunk.iter().enumerate() {
            segment.waypoints[k] = Waypoint {
                time_from_start_s: w.time_from_start_s - t0,
                ..*w
            };
        }
        out.push(segment);
        if end == waypoints.len() {
            break;
        }
        start = end - 1;
    }
    let count = out.len() as u32;
    for s in &mut out {
        s.segment_count = count;
    }
    out
}

/// The executor's answer to one segment.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cell::SegmentAck.v1")]
pub struct SegmentAck {
    pub plan_id: u64,
    pub segment_index: u32,
    /// `AckStatus` code.
    pub status: u32,
    /// `RejectReason` code; `None` when accepted.
    pub reason: u32,
    /// Offending waypoint, or `u32::MAX` when none applies.
    pub waypoint_index: u32,
    /// Offending joint (0-based), or `u32::MAX`.
    pub joint_index: u32,
    pub _reserved: u32,
    /// What was wrong and how to fix it.
    pub text: FixedText<REASON_CAPACITY>,
}

impl SegmentAck {
    /// An acceptance of `segment`.
    pub fn accepted(segment: &TrajectorySegment) -> Self {
        Self {
            plan_id: segment.plan_id,
            segment_index: segment.segment_index,
            status: AckStatus::Accepted.code(),
            reason: RejectReason::None.code(),
            waypoint_index: u32::MAX,
            joint_index: u32::MAX,
            _reserved: 0,
            text: FixedText::empty(),
        }
    }

    /// A rejection of `segment` for `reason`, explained by `text`.
    pub fn rejected(segment: &TrajectorySegment, reason: RejectReason, text: &str) -> Self {
        Self {
            status: AckStatus::Rejected.code(),
            reason: reason.code(),
            text: FixedText::truncated(text),
            ..Self::accepted(segment)
        }
    }

    /// Checks codes and text; returns status and reason.
    pub fn validate(&self) -> Result<(AckStatus, RejectReason), MessageError> {
        const M: &str = "SegmentAck";
        let status = decode(M, "status", self.status)?;
        let reason = decode(M, "reason", self.reason)?;
        text(M, "text", &self.text)?;
        Ok((status, reason))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_point_segment() -> TrajectorySegment {
        let mut segment = TrajectorySegment {
            waypoint_count: 2,
            ..TrajectorySegment::default()
        };
        segment.waypoints[1].time_from_start_s = 0.5;
        segment
    }

    #[test]
    fn a_corrupt_count_never_reads_past_the_array() {
        let mut s = two_point_segment();
        s.waypoint_count = u32::MAX;
        assert_eq!(s.waypoints().len(), SEGMENT_CAPACITY);
    }

    #[test]
    fn rejection_ack_carries_reason_and_text() {
        let ack = SegmentAck::rejected(
            &two_point_segment(),
            RejectReason::JointLimit,
            "J2 beyond 110°",
        );
        assert_eq!(
            ack.validate(),
            Ok((AckStatus::Rejected, RejectReason::JointLimit))
        );
        assert_eq!(ack.text.as_str(), Some("J2 beyond 110°"));
        let mut bad = ack;
        bad.status = 0;
        assert!(bad.validate().is_err());
    }
}
