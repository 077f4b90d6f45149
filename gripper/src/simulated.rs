//! A 2F-85 behind its registers, without I/O: what `gripper-sim` will serve over Modbus
//! (issue #22). It keeps the action request it was written, activates over a stated time,
//! moves its fingers toward the position request at the requested speed, stops on an
//! object where one is (a position the caller sets: the part's width), and reports faults
//! as the real one does: an action before activation is fault 0x07, and an injected major
//! fault stops everything until a new activation.

use crate::modbus::{Registers, Request, Response};
use crate::robotiq::{
    ACTION_REQUEST_REGISTER, ActionRequest, Activation, Object, REGISTERS, STATUS_REGISTER, Status,
    fault_is_major,
};

/// Modbus exception codes the gripper answers with.
const ILLEGAL_ADDRESS: u8 = 0x02;

/// How the simulated gripper behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulatedConfig {
    /// From the rACT edge to activation complete (s).
    pub activation_s: f64,
    /// gPO fully open and fully closed (what activation calibrates to).
    pub open_position: u8,
    pub closed_position: u8,
    /// Finger speed at rSP 0 and 255 (position counts per second).
    pub min_speed_counts_s: f64,
    pub max_speed_counts_s: f64,
}

impl Default for SimulatedConfig {
    /// A 2F-85: 20–150 mm/s over its 85 mm stroke, 227 counts of travel.
    fn default() -> Self {
        let counts_per_m = 227.0 / 0.085;
        Self {
            activation_s: 1.5,
            open_position: 3,
            closed_position: 230,
            min_speed_counts_s: 0.020 * counts_per_m,
            max_speed_counts_s: 0.150 * counts_per_m,
        }
    }
}

/// The simulated gripper's state.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedGripper {
    config: SimulatedConfig,
    request: ActionRequest,
    activation: Activation,
    /// Time left until the activation completes (s).
    activating_s: f64,
    /// The fingers' position (counts, fractional while moving).
    position: f64,
    object: Object,
    fault: u8,
    /// Where closing fingers meet an object (counts), if one is between them.
    object_at: Option<f64>,
}

impl SimulatedGripper {
    /// Powered up, not activated, fingers fully open.
    pub fn new(config: SimulatedConfig) -> Self {
        Self {
            config,
            request: ActionRequest::default(),
            activation: Activation::Reset,
            activating_s: 0.0,
            position: f64::from(config.open_position),
            object: Object::AtPosition,
            fault: 0,
            object_at: None,
        }
    }

    /// An object between the fingers that closing fingers meet at `position` (counts), or
    /// none.
    pub fn set_object(&mut self, position: Option<u8>) {
        self.object_at = position.map(f64::from);
    }

    /// A fault as if the gripper raised it (gFLT).
    pub fn inject_fault(&mut self, code: u8) {
        self.fault = code & 0x0F;
    }

    pub fn status(&self) -> Status {
        Status {
            activated: self.request.activate,
            going: self.request.go_to,
            activation: self.activation,
            object: self.object,
            fault: self.fault,
            controller_fault: 0,
            position_request: self.request.position,
            position: self.position.round().clamp(0.0, 255.0) as u8,
            current: if self.object == Object::ContactClosing {
                // Holding: the current grows with the force asked for (10 mA counts).
                10 + self.request.force / 4
            } else if self.object == Object::Moving {
                5
            } else {
                0
            },
        }
    }

    /// Serves one Modbus request.
    pub fn answer(&mut self, request: &Request) -> Response {
        match *request {
            Request::ReadHolding { start, count } => {
                if start != STATUS_REGISTER || usize::from(count) > REGISTERS {
                    return Response::Exception {
                        function: request.function(),
                        code: ILLEGAL_ADDRESS,
                    };
                }
                let registers = self.status().to_registers();
                match Registers::new(&registers[..usize::from(count)]) {
                    Some(values) => Response::ReadHolding { values },
                    None => Response::Exception {
                        function: request.function(),
                        code: ILLEGAL_ADDRESS,
                    },
                }
            }
            Request::WriteMultiple { start, values } => {
                let values = values.as_slice();
                if start != ACTION_REQUEST_REGISTER || values.len() != REGISTERS {
                    return Response::Exception {
                        function: request.function(),
                        code: ILLEGAL_ADDRESS,
                    };
                }
                self.write(ActionRequest::from_registers([
                    values[0], values[1], values[2],
                ]));
                Response::WriteMultiple {
                    start,
                    count: REGISTERS as u16,
                }
            }
        }
    }

    fn write(&mut self, request: ActionRequest) {
        let edge = request.activate && !self.request.activate;
        if !request.activate {
            self.activation = Activation::Reset;
        } else if edge {
            // A new activation clears any fault and calibrates the stroke.
            self.activation = Activation::InProgress;
            self.activating_s = self.config.activation_s;
            self.fault = 0;
        }
        if request.go_to && !request.activate {
            self.fault = 0x07;
        }
        if request.go_to && request.position != self.request.position {
            self.object = Object::Moving;
        }
        if request.go_to && !self.request.go_to {
            self.object = Object::Moving;
        }
        self.request = request;
    }

    /// Lets `dt_s` pass.
    pub fn step(&mut self, dt_s: f64) {
        if self.activation == Activation::InProgress {
            self.activating_s -= dt_s;
            if self.activating_s <= 0.0 {
                self.activation = Activation::Complete;
                self.position = f64::from(self.config.open_position);
                self.object = Object::AtPosition;
            }
            return;
        }
        let ready = self.activation == Activation::Complete && !fault_is_major(self.fault);
        if !ready || !self.request.go_to || self.object != Object::Moving {
            return;
        }
        let c = &self.config;
        let goal = f64::from(self.request.position)
            .clamp(f64::from(c.open_position), f64::from(c.closed_position));
        let speed = c.min_speed_counts_s
            + (c.max_speed_counts_s - c.min_speed_counts_s) * f64::from(self.request.speed) / 255.0;
        let closing = goal > self.position;
        let step = speed * dt_s;
        let next = if closing {
            (self.position + step).min(goal)
        } else {
            (self.position - step).max(goal)
        };
        // Fingers closing onto an object stop on it; one that is already wider than the
        // fingers' opening (it moved in between, or the fingers were told of it late)
        // stops them where they are: fingers never pass through an object.
        if closing && let Some(at) = self.object_at.filter(|at| *at <= next) {
            self.position = at.max(self.position);
            self.object = Object::ContactClosing;
            return;
        }
        self.position = next;
        if next == goal {
            self.object = Object::AtPosition;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(g: &mut SimulatedGripper, r: ActionRequest) -> Response {
        let values = Registers::new(&r.to_registers()).unwrap();
        g.answer(&Request::WriteMultiple {
            start: ACTION_REQUEST_REGISTER,
            values,
        })
    }

    fn status(g: &mut SimulatedGripper) -> Status {
        match g.answer(&Request::ReadHolding {
            start: STATUS_REGISTER,
            count: 3,
        }) {
            Response::ReadHolding { values } => {
                let v = values.as_slice();
                Status::from_registers([v[0], v[1], v[2]])
            }
            other => panic!("{other:?}"),
        }
    }

    fn run(g: &mut SimulatedGripper, seconds: f64) {
        for _ in 0..(seconds / 0.001).round() as usize {
            g.step(0.001);
        }
    }

    const ACTIVATE: ActionRequest = ActionRequest {
        activate: true,
        go_to: false,
        auto_release: false,
        release_closing: false,
        position: 0,
        speed: 0,
        force: 0,
    };

    fn close_to(position: u8) -> ActionRequest {
        ActionRequest {
            go_to: true,
            position,
            speed: 255,
            force: 128,
            ..ACTIVATE
        }
    }

    #[test]
    fn activation_takes_its_time_and_an_action_before_it_is_fault_7() {
        let mut g = SimulatedGripper::new(SimulatedConfig::default());
        write(
            &mut g,
            ActionRequest {
                activate: false,
                ..close_to(200)
            },
        );
        assert_eq!(status(&mut g).fault, 0x07);
        write(&mut g, ACTIVATE);
        assert_eq!(status(&mut g).activation, Activation::InProgress);
        assert_eq!(status(&mut g).fault, 0, "activation clears the fault");
        run(&mut g, 1.4);
        assert!(!status(&mut g).ready());
        run(&mut g, 0.2);
        let s = status(&mut g);
        assert!(s.ready() && s.activated, "{s:?}");
        assert_eq!(s.position, 3);
    }

    #[test]
    fn closing_stops_on_an_object_or_reaches_the_request_and_faults_need_a_new_activation() {
        let mut g = SimulatedGripper::new(SimulatedConfig::default());
        write(&mut g, ACTIVATE);
        run(&mut g, 2.0);
        g.set_object(Some(120));
        write(&mut g, close_to(230));
        assert_eq!(status(&mut g).object, Object::Moving);
        // 227 counts at 150 mm/s is 0.57 s; the object at 120 is met in about 0.3 s.
        run(&mut g, 0.2);
        assert_eq!(status(&mut g).object, Object::Moving);
        run(&mut g, 0.3);
        let s = status(&mut g);
        assert_eq!(
            (s.object, s.position, s.position_request),
            (Object::ContactClosing, 120, 230)
        );
        assert!(s.current > 0);
        // Open, take the object away, close on nothing: at the request.
        write(
            &mut g,
            ActionRequest {
                position: 3,
                ..close_to(3)
            },
        );
        run(&mut g, 1.0);
        assert_eq!(status(&mut g).position, 3);
        g.set_object(None);
        write(&mut g, close_to(200));
        run(&mut g, 1.0);
        let s = status(&mut g);
        assert_eq!((s.object, s.position), (Object::AtPosition, 200));
        // A major fault stops motion until re-activation.
        g.inject_fault(0x0E);
        write(&mut g, close_to(100));
        run(&mut g, 1.0);
        assert_eq!(status(&mut g).position, 200);
        write(
            &mut g,
            ActionRequest {
                activate: false,
                ..ActionRequest::default()
            },
        );
        write(&mut g, ACTIVATE);
        assert_eq!(status(&mut g).fault, 0);
        run(&mut g, 2.0);
        write(&mut g, close_to(100));
        run(&mut g, 1.0);
        assert_eq!(status(&mut g).position, 100);
    }

    #[test]
    fn registers_outside_the_map_are_refused_with_illegal_address() {
        let mut g = SimulatedGripper::new(SimulatedConfig::default());
        let read = g.answer(&Request::ReadHolding {
            start: 0x0000,
            count: 3,
        });
        assert_eq!(
            read,
            Response::Exception {
                function: 0x03,
                code: ILLEGAL_ADDRESS
            }
        );
        let short = g.answer(&Request::WriteMultiple {
            start: ACTION_REQUEST_REGISTER,
            values: Registers::new(&[0x0100]).unwrap(),
        });
        assert!(matches!(
            short,
            Response::Exception {
                code: ILLEGAL_ADDRESS,
                ..
            }
        ));
        assert_eq!(g.status().activation, Activation::Reset, "nothing written");
    }
}
