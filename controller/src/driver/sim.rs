//! A simulated IRB140 + 2F-85: rate-limited joint servos with one tick of delay, and the
//! simulated hand ([`Hand`]) on its flange.

use cell_robot::RobotModel;
use nalgebra::Isometry3;

use super::hand::Hand;
#[cfg(test)]
use super::hand::HandModel;
use super::{DriverCommand, DriverState, Joints, RobotDriver};

/// The simulated cell.
pub struct SimDriver {
    robot: RobotModel,
    base: Isometry3<f64>,
    speed: Joints,
    q: Joints,
    qd: Joints,
    /// The command received last tick, applied this tick (one-tick delay).
    pending: Option<DriverCommand>,
    hand: Hand,
    /// How far short of its command each joint's servo stops (rad): 0 for a healthy arm.
    held_back_rad: Joints,
}

impl SimDriver {
    /// A simulated arm at `q` carrying `hand`, jaws fully open, no part.
    pub fn new(robot: RobotModel, hand: Hand, base: Isometry3<f64>, q: Joints) -> Self {
        let speed = robot.velocity_limits();
        Self {
            robot,
            base,
            speed,
            q,
            qd: [0.0; 6],
            pending: None,
            hand,
            held_back_rad: [0.0; 6],
        }
    }

    /// A servo that stops `rad` short of its command on `joint` (0 … 5), as one held back
    /// by friction or a load does: it follows a motion that far behind and never closes
    /// the last of the gap.
    pub fn hold_back(&mut self, joint: usize, rad: f64) {
        self.held_back_rad[joint] = rad.abs();
    }

    fn flange(&self) -> Isometry3<f64> {
        self.base * self.robot.flange(&self.q)
    }

    #[cfg(test)]
    fn tcp(&self) -> Isometry3<f64> {
        match &self.hand.model {
            HandModel::Exact(h) => self.flange() * h.gripper.tcp(),
            HandModel::Physics(_) => unreachable!("the unit tests use the exact hand"),
        }
    }
}

impl RobotDriver for SimDriver {
    fn state(&self) -> DriverState {
        self.hand.with_arm(self.q, self.qd)
    }

    fn cycle(&mut self, command: &DriverCommand, dt_s: f64) -> DriverState {
        if let Some(previous) = self.pending {
            for i in 0..6 {
                let gap = previous.positions_rad[i] - self.q[i];
                let short = gap.signum() * gap.abs().min(self.held_back_rad[i]);
                let step = (gap - short).clamp(-self.speed[i] * dt_s, self.speed[i] * dt_s);
                self.q[i] += step;
                self.qd[i] = step / dt_s;
            }
            self.hand.command(previous.gripper);
        }
        self.pending = Some(*command);
        // One forward-kinematics evaluation per tick serves the jaw and the held part.
        let flange = self.flange();
        self.hand.step(dt_s, &flange);
        self.state()
    }

    fn place_part(&mut self, part: &cell_sim::PartPlacement) {
        self.hand.place_part(part);
    }

    fn reset(&mut self) {
        self.hand.reset();
    }

    fn gripper_counters(&self) -> Option<cell_gripper::client::Counters> {
        self.hand.gripper_counters()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::GripperTarget;
    use crate::driver::hand::ExactHand;
    use cell_config::GripperConfig;
    use cell_robot::GripperModel;

    fn sim() -> SimDriver {
        let q = [0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];
        SimDriver::new(
            RobotModel::builtin().unwrap(),
            Hand::exact(ExactHand::new(GripperModel::new(GripperConfig::default()))),
            Isometry3::identity(),
            q,
        )
    }

    fn part_at(pose: Isometry3<f64>) -> cell_sim::PartPlacement {
        cell_sim::PartPlacement {
            name: cell_sim::PartName::new("l").unwrap(),
            scale: 1.0,
            pose,
        }
    }

    fn hold(q: Joints, width: f64, close: bool) -> DriverCommand {
        DriverCommand {
            positions_rad: q,
            velocities_rad_s: [0.0; 6],
            gripper: GripperTarget {
                width_m: width,
                close,
            },
        }
    }

    #[test]
    fn joints_follow_one_tick_late_and_no_faster_than_their_limit() {
        let mut s = sim();
        let start = s.state().positions_rad;
        let mut target = start;
        target[0] += 1.0;
        let first = s.cycle(&hold(target, 0.085, false), 0.004);
        assert_eq!(
            first.positions_rad, start,
            "moved without the one-tick delay"
        );
        let second = s.cycle(&hold(target, 0.085, false), 0.004);
        let moved = second.positions_rad[0] - start[0];
        assert!(
            (moved - 200f64.to_radians() * 0.004).abs() < 1e-12,
            "{moved}"
        );
    }

    /// A simulator whose jaws hold a part placed at the TCP, closed to 30 mm; its joints
    /// and the part's placement.
    fn holding_a_part() -> (SimDriver, Joints, Isometry3<f64>) {
        let mut s = sim();
        let q = s.state().positions_rad;
        let tcp = s.tcp();
        s.place_part(&part_at(tcp));
        for _ in 0..300 {
            s.cycle(&hold(q, 0.03, true), 0.004);
        }
        (s, q, tcp)
    }

    #[test]
    fn the_part_attaches_on_close_and_stays_where_released() {
        let (mut s, q, _) = holding_a_part();
        let state = s.state();
        assert!(state.part_attached);
        assert!((state.gripper_width_m - 0.03).abs() < 1e-9);
        // Move J1: the part moves with the hand.
        let mut turned = q;
        turned[0] = 0.3;
        for _ in 0..300 {
            s.cycle(&hold(turned, 0.03, true), 0.004);
        }
        let carried = s.state().part_pose.unwrap();
        let tcp_now = s.tcp();
        assert!((carried.translation.vector - tcp_now.translation.vector).norm() < 1e-9);
        // Open: released where it is.
        for _ in 0..300 {
            s.cycle(&hold(turned, 0.085, false), 0.004);
        }
        assert!(!s.state().part_attached);
        assert_eq!(s.state().part_pose.unwrap(), carried);
    }

    #[test]
    fn jaws_shut_from_an_abandoned_task_leave_the_next_part_where_it_was_placed() {
        let (mut s, q, tcp) = holding_a_part();
        assert!(s.state().part_attached);
        // A new task's part, 5 cm from the jaws, which are still shut on the old grasp
        // (the plan that closed them was dropped): the arm moves away without it.
        let next = Isometry3::translation(0.05, 0.0, 0.0) * tcp;
        s.place_part(&part_at(next));
        let mut turned = q;
        turned[0] += 0.3;
        for _ in 0..300 {
            s.cycle(&hold(turned, 0.03, true), 0.004);
        }
        assert!(!s.state().part_attached);
        assert_eq!(s.state().part_pose, Some(next));
        // A close commanded after the placement grips it as usual.
        let at_part = s.tcp();
        s.place_part(&part_at(at_part));
        s.cycle(&hold(turned, 0.085, false), 0.004);
        for _ in 0..300 {
            s.cycle(&hold(turned, 0.03, true), 0.004);
        }
        assert!(s.state().part_attached);
    }

    #[test]
    fn closing_far_from_the_part_grips_nothing() {
        let mut s = sim();
        let q = s.state().positions_rad;
        s.place_part(&part_at(Isometry3::translation(0.2, -0.5, 0.0)));
        for _ in 0..400 {
            s.cycle(&hold(q, 0.03, true), 0.004);
        }
        assert!(!s.state().part_attached);
        assert!(s.state().gripper_width_m < 1e-9);
    }
}
