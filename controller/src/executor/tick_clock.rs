//! When each control tick starts and how far it moves the trajectory ([`TickClock`]):
//! every period on the host's clock, or with a robot-paced driver on the robot's message,
//! counted in the robot's cycles ([`RobotClock`]). [`super::control_loop`] waits on it
//! once a tick; nothing here allocates.

use crate::clock::{Instant, add_ns, elapsed_s, now, sleep_until};
use crate::driver::{RobotDriver, TickStart};

/// One tick's start, as the loop accounts for it.
#[derive(Debug, Clone, Copy)]
pub struct Tick {
    pub wake: Instant,
    /// How far the tick moves the trajectory (s).
    pub dt_s: f64,
    /// Since the previous tick's wake-up (s).
    pub measured_period_s: f64,
    /// How late the wake-up was (s): past the deadline, or for a robot-paced loop past
    /// one period after the previous tick (the robot's jitter and ours).
    pub late_s: f64,
    /// Ticks slept through (a frozen process): dropped, not run back to back.
    pub missed: u64,
}

/// The loop's tick schedule.
pub struct TickClock {
    period_s: f64,
    period_ns: i64,
    robot_paced: bool,
    robot: RobotClock,
    deadline: Instant,
    last_wake: Instant,
}

impl TickClock {
    pub fn new(period_s: f64, robot_paced: bool) -> Self {
        let start = now();
        Self {
            period_s,
            period_ns: (period_s * 1e9).round() as i64,
            robot_paced,
            robot: RobotClock::default(),
            deadline: start,
            last_wake: start,
        }
    }

    /// Waits for the next tick. How far the tick moves the trajectory on: a period; with
    /// a robot-paced driver as far as the robot's clock went, counted in its cycles.
    pub fn wait(&mut self, driver: &mut dyn RobotDriver) -> Tick {
        let period = self.period_s;
        self.deadline = add_ns(self.deadline, self.period_ns);
        let (wake, dt_s) = if self.robot_paced {
            // The robot's message starts the tick; half a period past the nominal time
            // without one (lost, or late), the tick runs anyway and the path goes on with
            // the robot's clock (the driver sends it unasked and counts the tick; after
            // its timeout it reports the robot silent).
            let started = driver.wait_for_robot(&add_ns(self.deadline, self.period_ns / 2));
            let wake = now();
            let ticks = match started {
                TickStart::Robot { cycles } => {
                    self.deadline = wake;
                    self.robot.heard(cycles)
                }
                TickStart::Deadline => self.robot.unheard(),
            };
            (wake, f64::from(ticks) * period)
        } else {
            sleep_until(self.deadline);
            (now(), period)
        };
        let measured_period_s = elapsed_s(self.last_wake, wake);
        let late_s = if self.robot_paced {
            (measured_period_s - period).max(0.0)
        } else {
            elapsed_s(self.deadline, wake)
        };
        self.last_wake = wake;
        let mut missed = 0;
        if late_s > 2.0 * period {
            // Frozen (SIGSTOP, a debugger, a stalled VM): the ticks it slept through are
            // gone. Running them back to back would sweep the command through the lost
            // time at once; the trajectory resumes where it stopped instead.
            missed = (late_s / period) as u64;
            self.deadline = wake;
        }
        Tick {
            wake,
            dt_s,
            measured_period_s,
            late_s,
            missed,
        }
    }

    /// Whether a tick whose work ended at `end` overran: past its deadline by a period.
    pub fn overran(&self, end: Instant) -> bool {
        elapsed_s(self.deadline, end) > self.period_s
    }
}

/// Ticks run without the robot's message, longer than this, are a controller that
/// stopped and went on, not messages late or lost (the EGM driver's catch-up window).
const MAX_TICKS_AHEAD_OF_ROBOT: u32 = 25;

/// The trajectory clock of a robot-paced loop, in the robot's cycles. A tick that runs
/// without the robot's message moves the path on a period, ahead of what the robot has
/// said of its clock; the cycles it reports next pay that back before the path moves
/// again. So the path keeps the robot's time however its messages come: lost (the
/// sequence numbers count them), late (the ticks already run stood for them), or from
/// a controller whose own clock lost cycles (a host that held it): then the path waits
/// for it, as many ticks as it ran ahead, not just one.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct RobotClock {
    /// Ticks run ahead of the robot's reported cycles.
    ahead: u32,
}

impl RobotClock {
    /// A tick without the robot's message: how many periods it moves the path (one).
    pub(super) fn unheard(&mut self) -> u32 {
        self.ahead = self.ahead.saturating_add(1);
        1
    }

    /// A tick on a message that reports `cycles` of the robot's since the last: how many
    /// periods it moves the path (those the ticks run without it have not yet covered).
    pub(super) fn heard(&mut self, cycles: u32) -> u32 {
        if self.ahead > MAX_TICKS_AHEAD_OF_ROBOT {
            // A silence that long ended the plan (the robot's timeout is shorter): the
            // returning controller's count starts afresh.
            self.ahead = 0;
            return cycles;
        }
        let paid = cycles.min(self.ahead);
        self.ahead -= paid;
        cycles - paid
    }
}
