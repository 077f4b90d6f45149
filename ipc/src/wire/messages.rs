//! Each message's fields in wire order (see the module above for the encoding).

use super::{Reader, WireError, WireKind, WireMessage, Writer};
use crate::messages::{
    CommandAck, ExecutorCommand, JOINTS, JointState, LoopTiming, MessageError, PlacementRequest,
    PlanEvent, SEGMENT_CAPACITY, SegmentAck, TablePose, TrajectorySegment, Waypoint,
};

fn put_table_pose(out: &mut Writer<'_>, p: &TablePose) {
    out.f64s(&[p.x_m, p.y_m, p.yaw_rad]);
    out.u32(p.placement_id);
}

fn take_table_pose(input: &mut Reader<'_>) -> Result<TablePose, WireError> {
    Ok(TablePose {
        x_m: input.f64()?,
        y_m: input.f64()?,
        yaw_rad: input.f64()?,
        placement_id: input.u32()?,
        _reserved: 0,
    })
}

impl WireMessage for PlacementRequest {
    const KIND: WireKind = WireKind::PlacementRequest;
    fn put(&self, out: &mut Writer<'_>) {
        out.u64(self.request_id);
        out.text(&self.arm);
        out.text(&self.object);
        out.f64(self.object_scale);
        put_table_pose(out, &self.start);
        put_table_pose(out, &self.goal);
        out.u32(self.support);
        out.u32(self.start_from);
    }
    fn take(&mut self, input: &mut Reader<'_>) -> Result<(), WireError> {
        *self = PlacementRequest {
            request_id: input.u64()?,
            arm: input.text("arm")?,
            object: input.text("object")?,
            object_scale: input.f64()?,
            start: take_table_pose(input)?,
            goal: take_table_pose(input)?,
            support: input.u32()?,
            start_from: input.u32()?,
        };
        Ok(())
    }
    fn check(&self) -> Result<(), MessageError> {
        self.validate().map(|_| ())
    }
}

impl WireMessage for PlanEvent {
    const KIND: WireKind = WireKind::PlanEvent;
    fn put(&self, out: &mut Writer<'_>) {
        out.u64(self.request_id);
        for v in [self.kind, self.reason, self.regrasps, self.segments] {
            out.u32(v);
        }
        out.f64s(&[self.plan_time_s, self.duration_s, self.progress]);
        out.u32(self.alternatives);
        out.f64s(&self.runner_up_s);
        out.u32(self.from_hand);
        out.pose(&self.part_goal);
        out.pose(&self.part_final);
        out.text(&self.text);
    }
    fn take(&mut self, input: &mut Reader<'_>) -> Result<(), WireError> {
        *self = PlanEvent {
            request_id: input.u64()?,
            kind: input.u32()?,
            reason: input.u32()?,
            regrasps: input.u32()?,
            segments: input.u32()?,
            plan_time_s: input.f64()?,
            duration_s: input.f64()?,
            progress: input.f64()?,
            alternatives: input.u32()?,
            runner_up_s: {
                let mut costs = [0.0; crate::RUNNERS_UP];
                input.f64s(&mut costs)?;
                costs
            },
            from_hand: input.u32()?,
            part_goal: input.pose()?,
            part_final: input.pose()?,
            text: input.text("text")?,
        };
        Ok(())
    }
    fn check(&self) -> Result<(), MessageError> {
        self.validate().map(|_| ())
    }
}

impl WireMessage for TrajectorySegment {
    const KIND: WireKind = WireKind::TrajectorySegment;
    fn put(&self, out: &mut Writer<'_>) {
        out.u64(self.plan_id);
        for v in [
            self.segment_index,
            self.segment_count,
            self.waypoint_count,
            self.flags,
        ] {
            out.u32(v);
        }
        out.pose(&self.part_pose);
        out.text(&self.object);
        out.f64(self.object_scale);
        out.u64(self.replaces_plan_id);
        out.f64(self.replace_at_s);
        // A count over the capacity is sent as it is and refused by the receiver.
        for w in self.waypoints() {
            out.f64(w.time_from_start_s);
            out.f64s(&w.positions_rad);
            out.f64s(&w.velocities_rad_s);
            out.u32(w.gripper);
            out.f64(w.gripper_width_m);
        }
    }
    fn take(&mut self, input: &mut Reader<'_>) -> Result<(), WireError> {
        self.plan_id = input.u64()?;
        self.segment_index = input.u32()?;
        self.segment_count = input.u32()?;
        self.waypoint_count = input.u32()?;
        self.flags = input.u32()?;
        self.part_pose = input.pose()?;
        self.object = input.text("object")?;
        self.object_scale = input.f64()?;
        self.replaces_plan_id = input.u64()?;
        self.replace_at_s = input.f64()?;
        let count = self.waypoint_count as usize;
        if count == 0 || count > SEGMENT_CAPACITY {
            return Err(WireError::WaypointCount(self.waypoint_count));
        }
        for w in &mut self.waypoints[..count] {
            w.time_from_start_s = input.f64()?;
            input.f64s(&mut w.positions_rad)?;
            input.f64s(&mut w.velocities_rad_s)?;
            w.gripper = input.u32()?;
            w._reserved = 0;
            w.gripper_width_m = input.f64()?;
        }
        // Nothing of an earlier segment stays behind the count.
        self.waypoints[count..].fill(Waypoint::default());
        Ok(())
    }
    /// What a segment means against the arm is the executor's check (`check_segment`),
    /// run on every segment it receives, local or bridged; the wire checks its shape.
    fn check(&self) -> Result<(), MessageError> {
        Ok(())
    }
}

impl WireMessage for SegmentAck {
    const KIND: WireKind = WireKind::SegmentAck;
    fn put(&self, out: &mut Writer<'_>) {
        out.u64(self.plan_id);
        for v in [
            self.segment_index,
            self.status,
            self.reason,
            self.waypoint_index,
            self.joint_index,
        ] {
            out.u32(v);
        }
        out.text(&self.text);
    }
    fn take(&mut self, input: &mut Reader<'_>) -> Result<(), WireError> {
        *self = SegmentAck {
            plan_id: input.u64()?,
            segment_index: input.u32()?,
            status: input.u32()?,
            reason: input.u32()?,
            waypoint_index: input.u32()?,
            joint_index: input.u32()?,
            _reserved: 0,
            text: input.text("text")?,
        };
        Ok(())
    }
    fn check(&self) -> Result<(), MessageError> {
        self.validate().map(|_| ())
    }
}

impl WireMessage for ExecutorCommand {
    const KIND: WireKind = WireKind::ExecutorCommand;
    fn put(&self, out: &mut Writer<'_>) {
        out.u64(self.sequence);
        out.u32(self.kind);
        out.u32(self.origin);
        out.f64(self.speed_fraction);
    }
    fn take(&mut self, input: &mut Reader<'_>) -> Result<(), WireError> {
        *self = ExecutorCommand {
            sequence: input.u64()?,
            kind: input.u32()?,
            origin: input.u32()?,
            speed_fraction: input.f64()?,
        };
        Ok(())
    }
    fn check(&self) -> Result<(), MessageError> {
        self.validate().map(|_| ())
    }
}

impl WireMessage for CommandAck {
    const KIND: WireKind = WireKind::CommandAck;
    fn put(&self, out: &mut Writer<'_>) {
        out.u64(self.sequence);
        out.u32(self.accepted);
        out.u32(self.mode);
        out.text(&self.text);
    }
    fn take(&mut self, input: &mut Reader<'_>) -> Result<(), WireError> {
        *self = CommandAck {
            sequence: input.u64()?,
            accepted: input.u32()?,
            mode: input.u32()?,
            text: input.text("text")?,
        };
        Ok(())
    }
    fn check(&self) -> Result<(), MessageError> {
        self.validate().map(|_| ())
    }
}

impl WireMessage for JointState {
    const KIND: WireKind = WireKind::JointState;
    fn put(&self, out: &mut Writer<'_>) {
        out.u64(self.tick);
        out.f64(self.time_s);
        out.f64s(&self.positions_rad);
        out.f64s(&self.velocities_rad_s);
        out.f64s(&self.commanded_positions_rad);
        out.f64s(&self.commanded_velocities_rad_s);
        out.f64(self.gripper_width_m);
        out.pose(&self.part_pose);
        out.u32(self.part_attached);
        out.u32(self.part_status);
        out.text(&self.part_object);
        out.f64(self.part_scale);
        out.f64(self.jaw_contact_width_m);
        out.u32(self.gripper_fault);
        out.u32(self.mode);
        out.u64(self.active_plan_id);
        for v in [
            self.active_segment,
            self.active_waypoint,
            self.queued_segments,
        ] {
            out.u32(v);
        }
        out.u64(self.last_completed_plan_id);
        out.u32(self.last_abort);
        out.u32(self.executor_pid);
        out.u64(self.last_aborted_plan_id);
        out.f64s(&[self.speed_fraction, self.time_scale]);
        out.u32(self.operator_hold);
        out.u32(self.abort_joint);
        out.f64s(&[self.abort_error, self.stop_distance_rad]);
        let t = &self.timing;
        out.f64s(&[t.nominal_period_s, t.last_period_s, t.max_jitter_s]);
        for v in [
            t.overruns,
            t.log_samples,
            t.log_dropped,
            t.publish_failures,
            t.driver_malformed,
            t.driver_foreign,
            t.driver_missed,
            t.driver_timeouts,
        ] {
            out.u64(v);
        }
    }
    fn take(&mut self, input: &mut Reader<'_>) -> Result<(), WireError> {
        let mut joints = [[0.0; JOINTS]; 4];
        let tick = input.u64()?;
        let time_s = input.f64()?;
        for j in &mut joints {
            input.f64s(j)?;
        }
        let [positions, velocities, commanded, commanded_velocities] = joints;
        *self = JointState {
            tick,
            time_s,
            positions_rad: positions,
            velocities_rad_s: velocities,
            commanded_positions_rad: commanded,
            commanded_velocities_rad_s: commanded_velocities,
            gripper_width_m: input.f64()?,
            part_pose: input.pose()?,
            part_attached: input.u32()?,
            part_status: input.u32()?,
            part_object: input.text("part_object")?,
            part_scale: input.f64()?,
            jaw_contact_width_m: input.f64()?,
            gripper_fault: input.u32()?,
            mode: input.u32()?,
            active_plan_id: input.u64()?,
            active_segment: input.u32()?,
            active_waypoint: input.u32()?,
            queued_segments: input.u32()?,
            last_completed_plan_id: input.u64()?,
            last_abort: input.u32()?,
            executor_pid: input.u32()?,
            last_aborted_plan_id: input.u64()?,
            speed_fraction: input.f64()?,
            time_scale: input.f64()?,
            operator_hold: input.u32()?,
            abort_joint: input.u32()?,
            abort_error: input.f64()?,
            stop_distance_rad: input.f64()?,
            timing: LoopTiming {
                nominal_period_s: input.f64()?,
                last_period_s: input.f64()?,
                max_jitter_s: input.f64()?,
                overruns: input.u64()?,
                log_samples: input.u64()?,
                log_dropped: input.u64()?,
                publish_failures: input.u64()?,
                driver_malformed: input.u64()?,
                driver_foreign: input.u64()?,
                driver_missed: input.u64()?,
                driver_timeouts: input.u64()?,
            },
        };
        Ok(())
    }
    fn check(&self) -> Result<(), MessageError> {
        self.validate().map(|_| ())
    }
}
