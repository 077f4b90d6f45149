//! A simulated IRC5 in EGM joint mode, without its socket: what `egm-sim` runs.
//!
//! The controller's side of EGM as RAPID sets it up (`EGMSetupUC ROB_1, id, "default",
//! "ROB_1", \Joint`; `EGMActJoint`; `EGMRunJoint id, EGM_STOP_HOLD`): every cycle it reports
//! its measured joints; it follows the sensor's latest target through a joint servo that
//! lags by [`Irc5Settings::lag_s`] (with the sensor's speed reference fed forward over the
//! lag) and keeps the IRB140's speed, acceleration and position limits. Without a target
//! it holds where it is. When no sensor message came for `\CommTimeout`, RAPID's
//! `ERR_UDPUC_COMM` ends the EGM motion: the robot holds and reports EGM stopped; the
//! RAPID program's error handler runs `EGMRunJoint` again when the sensor is heard from.

use std::collections::VecDeque;

use cell_robot::RobotModel;

use crate::proto::{
    self, EgmFeedBack, EgmHeader, EgmJoints, EgmMciState, EgmMotorState, EgmPlanned,
    EgmRapidCtrlExecState, EgmRobot,
};
use crate::{JOINTS, to_degrees};

/// How the simulated controller behaves.
#[derive(Debug, Clone)]
pub struct Irc5Settings {
    /// The servo follows the target of this long ago (s).
    pub lag_s: f64,
    pub velocity_limits_rad_s: [f64; JOINTS],
    pub acceleration_limits_rad_s2: [f64; JOINTS],
    pub position_limits_rad: [(f64, f64); JOINTS],
    /// RAPID's `\CommTimeout` (s): EGM ends after this long without a sensor message.
    pub comm_timeout_s: f64,
    /// Convergence is met when every joint is this close to its target (rad).
    pub convergence_tolerance_rad: f64,
}

impl Irc5Settings {
    /// The IRB140 of `robot` with the cell's acceleration limits, a 15 ms lag and a 1 s
    /// communication timeout.
    pub fn irb140(robot: &RobotModel, acceleration_limits_rad_s2: [f64; JOINTS]) -> Self {
        Self {
            lag_s: 0.015,
            velocity_limits_rad_s: robot.velocity_limits(),
            acceleration_limits_rad_s2,
            position_limits_rad: std::array::from_fn(|i| {
                (robot.joints[i].lower_rad, robot.joints[i].upper_rad)
            }),
            comm_timeout_s: 1.0,
            convergence_tolerance_rad: 0.5f64.to_radians(),
        }
    }
}

/// What changed in the controller this step, for its event log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Irc5Event {
    /// `ERR_UDPUC_COMM`: EGM stopped after the communication timeout.
    CommTimeout,
    /// The error handler restarted `EGMRunJoint` on a new sensor message.
    EgmRestarted,
}

/// The simulated controller.
pub struct Irc5 {
    settings: Irc5Settings,
    time_s: f64,
    q: [f64; JOINTS],
    qd: [f64; JOINTS],
    /// Sensor targets (received at s, positions rad, velocities rad/s), oldest first.
    targets: VecDeque<(f64, [f64; JOINTS], [f64; JOINTS])>,
    /// The target the servo follows now: position, and the speed fed forward.
    goal: [f64; JOINTS],
    goal_speed: [f64; JOINTS],
    last_sensor_s: f64,
    egm_running: bool,
    seqno: u32,
}

impl Irc5 {
    /// At rest at `q`, EGM running (EGMRunJoint started now).
    pub fn new(settings: Irc5Settings, q: [f64; JOINTS]) -> Self {
        Self {
            settings,
            time_s: 0.0,
            q,
            qd: [0.0; JOINTS],
            targets: VecDeque::new(),
            goal: q,
            goal_speed: [0.0; JOINTS],
            last_sensor_s: 0.0,
            egm_running: true,
            seqno: 0,
        }
    }

    pub fn joints_rad(&self) -> [f64; JOINTS] {
        self.q
    }

    pub fn egm_running(&self) -> bool {
        self.egm_running
    }

    /// A sensor message arrived now with these targets.
    pub fn on_sensor(
        &mut self,
        positions_rad: [f64; JOINTS],
        velocities_rad_s: [f64; JOINTS],
    ) -> Option<Irc5Event> {
        self.last_sensor_s = self.time_s;
        let restarted = !self.egm_running;
        if restarted {
            // A new EGMRunJoint starts from where the robot stands.
            self.egm_running = true;
            self.targets.clear();
        }
        if positions_rad
            .iter()
            .chain(&velocities_rad_s)
            .all(|v| v.is_finite())
        {
            self.targets
                .push_back((self.time_s, positions_rad, velocities_rad_s));
        }
        restarted.then_some(Irc5Event::EgmRestarted)
    }

    /// Advances the controller by `dt_s`.
    pub fn step(&mut self, dt_s: f64) -> Option<Irc5Event> {
        self.time_s += dt_s;
        let mut event = None;
        if self.egm_running && self.time_s - self.last_sensor_s > self.settings.comm_timeout_s {
            self.egm_running = false;
            self.targets.clear();
            self.goal = self.q;
            self.goal_speed = [0.0; JOINTS];
            event = Some(Irc5Event::CommTimeout);
        }
        // The newest target at least the lag old; older ones are done with.
        let due = self.time_s - self.settings.lag_s;
        while self.targets.len() > 1 && self.targets[1].0 <= due {
            self.targets.pop_front();
        }
        if let Some(&(at, position, velocity)) = self.targets.front()
            && at <= due
        {
            // The speed reference carries the target over the lag: with it the servo's lag
            // costs no tracking error on a smooth path. Never further: with no newer target
            // the robot holds its last one rather than guess on.
            let ahead = (self.time_s - at).min(self.settings.lag_s);
            self.goal = std::array::from_fn(|j| position[j] + velocity[j] * ahead);
            self.goal_speed = velocity;
        }
        let s = &self.settings;
        for j in 0..JOINTS {
            let goal = self.goal[j].clamp(s.position_limits_rad[j].0, s.position_limits_rad[j].1);
            let v_max = s.velocity_limits_rad_s[j];
            let dv = s.acceleration_limits_rad_s2[j] * dt_s;
            // Reach the goal by the step's end, as fast as still allows stopping there with
            // the acceleration limit (unless the goal itself moves on at its speed).
            let error = goal - self.q[j];
            let a_max = s.acceleration_limits_rad_s2[j];
            let stop_speed = (2.0 * a_max * error.abs()).sqrt() + self.goal_speed[j].abs();
            let wanted = (error / dt_s)
                .clamp(-stop_speed, stop_speed)
                .clamp(-v_max, v_max);
            let v = wanted.clamp(self.qd[j] - dv, self.qd[j] + dv);
            self.q[j] = (self.q[j] + v * dt_s)
                .clamp(s.position_limits_rad[j].0, s.position_limits_rad[j].1);
            self.qd[j] = v;
        }
        event
    }

    /// This cycle's `EgmRobot` message.
    pub fn message(&mut self) -> EgmRobot {
        use proto::egm_header::MessageType;
        use proto::egm_mci_state::MciStateType;
        use proto::egm_motor_state::MotorStateType;
        use proto::egm_rapid_ctrl_exec_state::RapidCtrlExecStateType;
        self.seqno = self.seqno.wrapping_add(1);
        let converged = self
            .q
            .iter()
            .zip(&self.goal)
            .all(|(q, g)| (q - g).abs() <= self.settings.convergence_tolerance_rad);
        let joints = |rad: &[f64; JOINTS]| EgmJoints {
            joints: to_degrees(rad).to_vec(),
        };
        EgmRobot {
            header: Some(EgmHeader {
                seqno: Some(self.seqno),
                tm: Some((self.time_s * 1e3) as u32),
                mtype: Some(MessageType::MsgtypeData as i32),
            }),
            feed_back: Some(EgmFeedBack {
                joints: Some(joints(&self.q)),
                ..Default::default()
            }),
            planned: Some(EgmPlanned {
                joints: Some(joints(&self.goal)),
                ..Default::default()
            }),
            motor_state: Some(EgmMotorState {
                state: MotorStateType::MotorsOn as i32,
            }),
            mci_state: Some(EgmMciState {
                state: if self.egm_running {
                    MciStateType::MciRunning
                } else {
                    MciStateType::MciStopped
                } as i32,
            }),
            mci_convergence_met: Some(converged),
            rapid_exec_state: Some(EgmRapidCtrlExecState {
                state: RapidCtrlExecStateType::RapidRunning as i32,
            }),
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn irc5() -> Irc5 {
        let robot = RobotModel::builtin().unwrap();
        Irc5::new(Irc5Settings::irb140(&robot, [7.0; JOINTS]), [0.0; JOINTS])
    }

    #[test]
    fn the_servo_reaches_a_target_after_its_lag_within_its_limits() {
        let mut r = irc5();
        let mut target = [0.0; JOINTS];
        target[0] = 0.5;
        let mut previous = r.joints_rad();
        let mut previous_speed = 0.0;
        let mut moved_at = None;
        for tick in 0..1000 {
            r.on_sensor(target, [0.0; JOINTS]);
            r.step(0.004);
            let q = r.joints_rad();
            let speed = (q[0] - previous[0]) / 0.004;
            assert!(speed.abs() <= r.settings.velocity_limits_rad_s[0] + 1e-9);
            assert!((speed - previous_speed).abs() <= 7.0 * 0.004 + 1e-9);
            if moved_at.is_none() && q[0] != 0.0 {
                moved_at = Some(tick);
            }
            previous = q;
            previous_speed = speed;
        }
        // 15 ms of lag at 4 ms a step: still at the start for the first three steps.
        assert_eq!(moved_at, Some(3));
        assert!(
            (r.joints_rad()[0] - 0.5).abs() < 1e-6,
            "{:?}",
            r.joints_rad()
        );
        assert_eq!(r.message().mci_convergence_met, Some(true));
    }

    #[test]
    fn a_moving_target_with_its_speed_reference_is_tracked_within_its_lag() {
        // J4 swings at up to 1.2 rad/s and 7.2 rad/s² (within the IRB140's limits).
        let mut r = irc5();
        let target = |t: f64| -> ([f64; JOINTS], [f64; JOINTS]) {
            let mut p = [0.0; JOINTS];
            let mut v = [0.0; JOINTS];
            p[3] = 0.5 * (1.0 - (2.4 * t).cos());
            v[3] = 1.2 * (2.4 * t).sin();
            (p, v)
        };
        let mut worst: f64 = 0.0;
        for tick in 0..1000 {
            let t = tick as f64 * 0.004;
            let (p, v) = target(t);
            r.on_sensor(p, v);
            r.step(0.004);
            // What the robot measures one cycle on, against the target one cycle old.
            if tick > 10 {
                worst = worst.max((r.joints_rad()[3] - p[3]).abs());
            }
        }
        assert!(worst < 0.01, "tracking error {worst} rad");
    }

    #[test]
    fn silence_past_the_comm_timeout_stops_egm_and_a_message_restarts_it() {
        let mut r = irc5();
        let mut events = Vec::new();
        for _ in 0..300 {
            events.extend(r.step(0.004));
        }
        assert_eq!(events, vec![Irc5Event::CommTimeout]);
        assert!(!r.egm_running());
        assert_eq!(r.message().mci_state.unwrap().state, 2);
        assert_eq!(
            r.on_sensor([0.0; JOINTS], [0.0; JOINTS]),
            Some(Irc5Event::EgmRestarted)
        );
        assert_eq!(r.message().mci_state.unwrap().state, 3);
    }
}
