//! An operator's order carried out ([`Executor::apply`]): stop, hold, resume, reset and
//! speed, each as the mode it is taken in allows. [`super::server`] calls it with the
//! orders of validated command messages.

use cell_ipc::{ExecutorMode, FailureReason};

use super::health::not_ready;
use super::{CommandRefusal, Executor, Order, PATH_WINDOW_TICKS, Pause, StoppedBy};
use crate::driver::DriverState;

impl Executor {
    /// An operator command; returns the mode after it.
    pub fn apply(
        &mut self,
        order: Order,
        measured: &DriverState,
    ) -> Result<ExecutorMode, CommandRefusal> {
        let remote = matches!(order, Order::RemoteResume | Order::RemoteReset);
        if remote && self.operator_stopped == Some(StoppedBy::ItsHost) {
            return Err(CommandRefusal::StoppedOnItsHost);
        }
        match order {
            Order::Speed(fraction) => {
                self.speed = if fraction.is_finite() {
                    fraction.clamp(0.0, 1.0)
                } else {
                    self.speed
                };
                if self.pause == Pause::None && self.mode != ExecutorMode::Fault {
                    self.target_scale = self.speed;
                }
            }
            Order::Stop | Order::RemoteStop | Order::CellStop => {
                // An operator's stop stands until the operator lifts it; the cell's own
                // does not override one, nor a remote one the arm's own host's.
                self.operator_stopped = match (order, self.operator_stopped) {
                    (Order::Stop, _) => Some(StoppedBy::ItsHost),
                    (Order::RemoteStop, None) => Some(StoppedBy::PlannerHost),
                    (_, kept) => kept,
                };
                if self.mode == ExecutorMode::Fault {
                    self.drop_all(FailureReason::Stopped);
                } else if self.active.is_some() {
                    self.predict_stop_distance();
                    self.pause = Pause::Stop;
                    self.target_scale = 0.0;
                    self.mode = ExecutorMode::Stopping;
                } else {
                    self.drop_all(FailureReason::Stopped);
                    self.pause = Pause::None;
                    self.mode = ExecutorMode::Holding;
                }
            }
            Order::Hold => {
                if self.mode != ExecutorMode::Fault && self.pause != Pause::Stop {
                    if self.pause != Pause::Operator {
                        self.predict_stop_distance();
                    }
                    self.pause = Pause::Operator;
                    self.target_scale = 0.0;
                    self.mode = if self.active.is_some() && self.time_scale > 0.0 {
                        ExecutorMode::Stopping
                    } else {
                        ExecutorMode::Holding
                    };
                }
            }
            Order::Resume | Order::RemoteResume => {
                if self.mode == ExecutorMode::Fault {
                    return Err(CommandRefusal::ResumeInFault);
                }
                self.operator_stopped = None;
                if self.pause != Pause::Stop {
                    self.pause = Pause::None;
                    self.target_scale = self.speed;
                    self.underrun_waited_s = 0.0;
                    self.mode = if self.active.is_some() || !self.queue.is_empty() {
                        ExecutorMode::Executing
                    } else {
                        ExecutorMode::Idle
                    };
                }
            }
            Order::Reset | Order::RemoteReset => {
                if let Some(why) = not_ready(measured.health) {
                    return Err(CommandRefusal::RobotNotReady(why));
                }
                let moving = self.command.velocities_rad_s.iter().any(|v| *v != 0.0);
                if moving && self.mode != ExecutorMode::Fault {
                    return Err(CommandRefusal::Moving(self.mode));
                }
                self.operator_stopped = None;
                self.hold_on_robot = false;
                self.drop_all(FailureReason::Stopped);
                if measured.positions_rad.iter().all(|q| q.is_finite()) {
                    self.command.positions_rad = measured.positions_rad;
                }
                self.command.velocities_rad_s = [0.0; 6];
                self.recent = [self.command.positions_rad; PATH_WINDOW_TICKS];
                self.time_scale = self.speed;
                self.target_scale = self.speed;
                self.pause = Pause::None;
                self.mode = ExecutorMode::Idle;
            }
        }
        Ok(self.mode)
    }
}
