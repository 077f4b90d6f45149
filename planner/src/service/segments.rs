//! Between the messages and the planner: a placement request as the planner's request,
//! and a motion plan as the executor's trajectory segments.

use cell_ipc::{
    FixedText, OBJECT_CAPACITY, PlacementRequest, Pose, SEGMENT_CAPACITY,
    SEGMENT_SETS_PART_POSE_FLAG, SupportMode as Wire, TrajectorySegment, Waypoint,
};
use nalgebra::Isometry3;

use crate::motion::{MotionPlan, Move};
use crate::plan::{PlanRequest, SupportMode, TablePose};

/// What a (validated) placement request asks the planner.
pub fn plan_request(r: &PlacementRequest) -> PlanRequest {
    let support = match Wire::try_from(r.support) {
        Ok(Wire::Planar) => SupportMode::Planar,
        Ok(Wire::Pin) => SupportMode::Pin,
        _ => SupportMode::Mixed,
    };
    let pose = |p: &cell_ipc::TablePose| TablePose {
        x_m: p.x_m,
        y_m: p.y_m,
        yaw_rad: p.yaw_rad,
        placement: p.placement_id as usize,
    };
    PlanRequest {
        start: pose(&r.start),
        goal: pose(&r.goal),
        support,
        planar_spot_xy: None,
        start_kind: crate::placement::PlacementKind::Planar,
    }
}

/// The part a plan starts from: which (as the request named it) and where it rests.
pub struct PartAt {
    pub object: FixedText<OBJECT_CAPACITY>,
    pub scale: f64,
    pub pose: Isometry3<f64>,
}

/// One segment per move (moves longer than a segment's capacity are split, the next
/// chunk starting at the previous one's last waypoint). With `part`, the first segment
/// tells the executor which part rests where (a new part in the scene); without, the plan
/// moves the part the scene has. Also: the index of each move's first segment. The sender
/// sets each segment's `segment_count` (it knows whether more may follow).
pub fn to_segments(
    plan_id: u64,
    motion: &MotionPlan,
    part: Option<&PartAt>,
) -> (Vec<Box<TrajectorySegment>>, Vec<usize>) {
    let (mut out, mut firsts) = (Vec::new(), Vec::new());
    append_segments(&mut out, &mut firsts, plan_id, &motion.moves);
    if let Some(part) = part {
        set_part(&mut out, part);
    }
    (out, firsts)
}

/// [`to_segments`] of `moves`, continuing the plan's segments `out` (and the index of
/// each move's first segment, `firsts`).
pub fn append_segments(
    out: &mut Vec<Box<TrajectorySegment>>,
    firsts: &mut Vec<usize>,
    plan_id: u64,
    moves: &[Move],
) {
    for m in moves {
        firsts.push(out.len());
        let mut start = 0;
        while start + 1 < m.waypoints.len() || (start == 0 && !m.waypoints.is_empty()) {
            let end = (start + SEGMENT_CAPACITY).min(m.waypoints.len());
            let chunk = &m.waypoints[start..end];
            let t0 = chunk[0].time_s;
            let mut segment = Box::new(TrajectorySegment {
                plan_id,
                segment_index: out.len() as u32,
                ..TrajectorySegment::default()
            });
            for (k, w) in chunk.iter().enumerate() {
                segment.waypoints[k] = Waypoint {
                    time_from_start_s: w.time_s - t0,
                    positions_rad: w.positions,
                    velocities_rad_s: w.velocities,
                    gripper: w.gripper.code(),
                    _reserved: 0,
                    gripper_width_m: w.gripper_width_m,
                };
            }
            segment.waypoint_count = chunk.len() as u32;
            out.push(segment);
            if end == m.waypoints.len() {
                break;
            }
            start = end - 1;
        }
    }
}

/// The plan's first segment tells the executor that `part` rests where it says.
pub fn set_part(segments: &mut [Box<TrajectorySegment>], part: &PartAt) {
    if let Some(first) = segments.first_mut() {
        first.flags |= SEGMENT_SETS_PART_POSE_FLAG;
        first.part_pose = Pose::from_isometry(&part.pose);
        first.object = part.object;
        first.object_scale = part.scale;
    }
}

/// Duration of each segment (s).
pub fn durations(segments: &[Box<TrajectorySegment>]) -> Vec<f64> {
    segments
        .iter()
        .map(|s| s.waypoints().last().map_or(0.0, |w| w.time_from_start_s))
        .collect()
}
