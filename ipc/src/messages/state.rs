//! `cell/<arm>/state`: what the executor measured and commanded, every control tick.

use iceoryx2::prelude::ZeroCopySend;

use super::{JOINTS, MessageError, MessageProblem, OBJECT_CAPACITY, Pose, decode, finite, text};
use crate::{ExecutorMode, FailureReason, FixedText, PartStatus};

/// Control loop timing counters since the executor started.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
pub struct LoopTiming {
    /// Configured period (s).
    pub nominal_period_s: f64,
    /// Last measured period between wake-ups (s).
    pub last_period_s: f64,
    /// Largest |period − nominal| seen (s).
    pub max_jitter_s: f64,
    /// Ticks whose work finished after their deadline.
    pub overruns: u64,
    /// Samples handed to the rerun logger (after its rate limit).
    pub log_samples: u64,
    /// Samples and events dropped because the logger had fallen behind.
    pub log_dropped: u64,
    /// State samples that could not be published (no shared memory left).
    pub publish_failures: u64,
    /// Robot driver (EGM): datagrams that were not a well-formed robot message, ignored.
    pub driver_malformed: u64,
    /// Datagrams from an address other than the robot's, ignored.
    pub driver_foreign: u64,
    /// Robot messages missing from the sequence.
    pub driver_missed: u64,
    /// Ticks that ran without a robot message.
    pub driver_timeouts: u64,
}

/// The executor's state at one tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("cell::JointState.v6")]
pub struct JointState {
    /// Control tick number since the executor started.
    pub tick: u64,
    /// Executor clock (s since start).
    pub time_s: f64,
    /// Measured by the driver.
    pub positions_rad: [f64; JOINTS],
    pub velocities_rad_s: [f64; JOINTS],
    /// Sent to the driver this tick.
    pub commanded_positions_rad: [f64; JOINTS],
    pub commanded_velocities_rad_s: [f64; JOINTS],
    /// Measured jaw opening (m).
    pub gripper_width_m: f64,
    /// Where the part is (world frame), as the driver models it.
    pub part_pose: Pose,
    /// 1 when the part moves with the gripper.
    pub part_attached: u32,
    /// `PartStatus` code: no part, resting, moving or held.
    pub part_status: u32,
    /// Which part is in the scene (as the task that placed it named it: a built-in name or
    /// a mesh path) and its scale; empty and 0 with no part.
    pub part_object: FixedText<OBJECT_CAPACITY>,
    pub part_scale: f64,
    /// The opening at which closing jaws would meet the part where the simulated world
    /// has it now (m), what a gripper simulator beside the cell stops its fingers at;
    /// negative when no part lies between the pads, or nothing simulates the part.
    pub jaw_contact_width_m: f64,
    /// The gripper's fault, 0 when none: a Robotiq gFLT code,
    /// [`GRIPPER_ACTIVATION_FAILED`] when the activation did not complete, or
    /// [`GRIPPER_NOT_ACTIVATED`] when it lost its activation.
    pub gripper_fault: u32,
    /// `ExecutorMode` code.
    pub mode: u32,
    /// Plan being executed, 0 when none.
    pub active_plan_id: u64,
    pub active_segment: u32,
    pub active_waypoint: u32,
    /// Accepted segments not yet started.
    pub queued_segments: u32,
    /// The last plan whose final segment finished, 0 before any.
    pub last_completed_plan_id: u64,
    /// `FailureReason` of the last abort (`PathTolerance`, `Stopped`, `Underrun`, …),
    /// `None` before any.
    pub last_abort: u32,
    /// The executor's process id: a reader whose state has gone stale can tell a dead
    /// executor from a frozen or starved one (same host only).
    pub executor_pid: u32,
    /// The plan that abort ended, 0 before any: a planner ends that request with
    /// `last_abort` as its reason.
    pub last_aborted_plan_id: u64,
    /// The operator's speed override (0 … 1) ...
    pub speed_fraction: f64,
    /// ... and the rate the trajectory clock runs at now (it ramps to the override, or
    /// to 0 in a stop or hold, within every joint's acceleration limit).
    pub time_scale: f64,
    /// 1 while the operator keeps the arm still on purpose (a hold, or speed 0): a plan
    /// waiting on it is not stalled.
    pub operator_hold: u32,
    /// The joint (1 … 6) the last abort names, 0 when it names none ...
    pub abort_joint: u32,
    /// ... and its error then: rad from its goal (`GoalToleranceViolated`) or from its
    /// path (`PathTolerance`), or rad/s when it was still moving at its goal.
    pub abort_error: f64,
    /// The largest joint travel the running (or last) stop or hold was predicted to need
    /// when it began (rad), 0 before any.
    pub stop_distance_rad: f64,
    pub timing: LoopTiming,
}

/// [`JointState::gripper_fault`] of an activation that did not complete in time (beyond
/// the gripper's own 4-bit codes).
pub const GRIPPER_ACTIVATION_FAILED: u32 = 0x100;
/// [`JointState::gripper_fault`] of a gripper that reports itself no longer activated
/// (power-cycled, or reset by someone else).
pub const GRIPPER_NOT_ACTIVATED: u32 = 0x101;

impl JointState {
    /// Checks codes and numbers; returns the decoded mode.
    pub fn validate(&self) -> Result<ExecutorMode, MessageError> {
        const M: &str = "JointState";
        finite(M, "positions_rad", &self.positions_rad)?;
        finite(M, "velocities_rad_s", &self.velocities_rad_s)?;
        finite(M, "commanded_positions_rad", &self.commanded_positions_rad)?;
        finite(
            M,
            "commanded_velocities_rad_s",
            &self.commanded_velocities_rad_s,
        )?;
        finite(
            M,
            "time_s",
            &[
                self.time_s,
                self.gripper_width_m,
                self.jaw_contact_width_m,
                self.abort_error,
                self.stop_distance_rad,
                self.part_scale,
            ],
        )?;
        for (field, value) in [
            ("speed_fraction", self.speed_fraction),
            ("time_scale", self.time_scale),
        ] {
            if !(0.0..=1.0).contains(&value) {
                let problem = MessageProblem::OutOfRange {
                    value,
                    min: 0.0,
                    max: 1.0,
                };
                return Err(MessageError::new(M, field, problem));
            }
        }
        if self.operator_hold > 1 {
            let problem = MessageProblem::NotAFlag(self.operator_hold);
            return Err(MessageError::new(M, "operator_hold", problem));
        }
        if !self.part_pose.is_valid() {
            return Err(MessageError::new(M, "part_pose", MessageProblem::NotAPose));
        }
        decode::<FailureReason>(M, "last_abort", self.last_abort)?;
        decode::<PartStatus>(M, "part_status", self.part_status)?;
        text(M, "part_object", &self.part_object)?;
        decode(M, "mode", self.mode)
    }
}
