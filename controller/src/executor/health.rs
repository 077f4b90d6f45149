//! What a driver's health and a gripper's mean for the control logic: the fault each
//! stands for, if any. [`super::follow`] checks them every tick; [`super::commands`]
//! before a reset.

use cell_ipc::FailureReason;

use crate::driver::{DriverHealth, GripperHealth};

/// The fault a gripper's health means, if any (activating is a wait, not a fault).
pub fn gripper_not_ready(health: GripperHealth) -> Option<FailureReason> {
    match health {
        GripperHealth::Ready | GripperHealth::Activating => None,
        GripperHealth::Silent => Some(FailureReason::GripperSilent),
        GripperHealth::Fault(_) | GripperHealth::ActivationFailed | GripperHealth::Deactivated => {
            Some(FailureReason::GripperFault)
        }
    }
}

/// The fault a driver's health means, if any.
pub fn not_ready(health: DriverHealth) -> Option<FailureReason> {
    match health {
        DriverHealth::Ready => None,
        DriverHealth::Silent => Some(FailureReason::RobotSilent),
        DriverHealth::MotorsOff => Some(FailureReason::MotorsOff),
        DriverHealth::EgmNotRunning => Some(FailureReason::EgmNotRunning),
        DriverHealth::RapidStopped => Some(FailureReason::RapidStopped),
    }
}
