//! The 2F-85's registers (Robotiq's 2F-85/2F-140 manual, "Control"): three output
//! registers from 0x03E8 the robot writes, three input registers from 0x07D0 it reads,
//! each register two bytes, big-endian, the manual's byte 0 first.
//!
//! | output byte | | input byte | |
//! |---|---|---|---|
//! | 0 | action request: rACT (bit 0), rGTO (3), rATR (4), rARD (5) | 0 | status: gACT (bit 0), gGTO (3), gSTA (4–5), gOBJ (6–7) |
//! | 1, 2 | reserved | 1 | reserved |
//! | 3 | rPR, position request (0 open … 255 closed) | 2 | gFLT (low nibble), kFLT (high) |
//! | 4 | rSP, speed | 3 | gPR, echo of the position request |
//! | 5 | rFR, force | 4 | gPO, position |
//! | | | 5 | gCU, current (×10 mA) |

/// First output register: the action request.
pub const ACTION_REQUEST_REGISTER: u16 = 0x03E8;
/// First input register: the status.
pub const STATUS_REGISTER: u16 = 0x07D0;
/// Registers on each side.
pub const REGISTERS: usize = 3;
/// The unit id a 2F-85 answers to unless reconfigured.
pub const DEFAULT_UNIT_ID: u8 = 9;

/// What the robot asks of the gripper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ActionRequest {
    /// rACT: activate (a 0 → 1 edge starts the activation, 0 resets).
    pub activate: bool,
    /// rGTO: go to the requested position.
    pub go_to: bool,
    /// rATR: automatic release (an emergency opening, slow, ignoring the rest).
    pub auto_release: bool,
    /// rARD: automatic release direction, open (false) or close (true).
    pub release_closing: bool,
    /// rPR: 0 fully open … 255 fully closed.
    pub position: u8,
    /// rSP: 0 slowest … 255 fastest.
    pub speed: u8,
    /// rFR: 0 least … 255 most grip force.
    pub force: u8,
}

impl ActionRequest {
    pub fn to_registers(&self) -> [u16; REGISTERS] {
        let action = u8::from(self.activate)
            | u8::from(self.go_to) << 3
            | u8::from(self.auto_release) << 4
            | u8::from(self.release_closing) << 5;
        [
            u16::from(action) << 8,
            u16::from(self.position),
            u16::from(self.speed) << 8 | u16::from(self.force),
        ]
    }

    /// The request in `registers` (reserved bits ignored).
    pub fn from_registers(registers: [u16; REGISTERS]) -> Self {
        let action = (registers[0] >> 8) as u8;
        Self {
            activate: action & 1 != 0,
            go_to: action & 1 << 3 != 0,
            auto_release: action & 1 << 4 != 0,
            release_closing: action & 1 << 5 != 0,
            position: registers[1] as u8,
            speed: (registers[2] >> 8) as u8,
            force: registers[2] as u8,
        }
    }
}

/// gSTA: where the activation stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Activation {
    /// Reset or automatic release.
    #[default]
    Reset,
    InProgress,
    /// Not used by the 2F-85; kept so any two bits decode.
    Unused,
    Complete,
}

/// gOBJ: what the fingers are doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Object {
    /// Moving to the requested position, no object detected.
    #[default]
    Moving,
    /// Stopped on an object while opening.
    ContactOpening,
    /// Stopped on an object while closing: something is gripped.
    ContactClosing,
    /// At the requested position: no object in the way (or lost).
    AtPosition,
}

/// What the gripper reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Status {
    /// gACT: the activation bit echoed.
    pub activated: bool,
    /// gGTO: the go-to bit echoed.
    pub going: bool,
    pub activation: Activation,
    pub object: Object,
    /// gFLT (0 none; see [`fault_text`]).
    pub fault: u8,
    /// kFLT: the controller's own fault nibble (vendor diagnostic).
    pub controller_fault: u8,
    /// gPR: the position request echoed.
    pub position_request: u8,
    /// gPO: the fingers' position (0 open … 255 closed).
    pub position: u8,
    /// gCU: motor current, in 10 mA.
    pub current: u8,
}

impl Status {
    pub fn to_registers(&self) -> [u16; REGISTERS] {
        let activation = match self.activation {
            Activation::Reset => 0,
            Activation::InProgress => 1,
            Activation::Unused => 2,
            Activation::Complete => 3,
        };
        let object = match self.object {
            Object::Moving => 0,
            Object::ContactOpening => 1,
            Object::ContactClosing => 2,
            Object::AtPosition => 3,
        };
        let status =
            u8::from(self.activated) | u8::from(self.going) << 3 | activation << 4 | object << 6;
        let faults = (self.fault & 0x0F) | (self.controller_fault & 0x0F) << 4;
        [
            u16::from(status) << 8,
            u16::from(faults) << 8 | u16::from(self.position_request),
            u16::from(self.position) << 8 | u16::from(self.current),
        ]
    }

    pub fn from_registers(registers: [u16; REGISTERS]) -> Self {
        let status = (registers[0] >> 8) as u8;
        let faults = (registers[1] >> 8) as u8;
        Self {
            activated: status & 1 != 0,
            going: status & 1 << 3 != 0,
            activation: match (status >> 4) & 3 {
                0 => Activation::Reset,
                1 => Activation::InProgress,
                2 => Activation::Unused,
                _ => Activation::Complete,
            },
            object: match status >> 6 {
                0 => Object::Moving,
                1 => Object::ContactOpening,
                2 => Object::ContactClosing,
                _ => Object::AtPosition,
            },
            fault: faults & 0x0F,
            controller_fault: faults >> 4,
            position_request: registers[1] as u8,
            position: (registers[2] >> 8) as u8,
            current: registers[2] as u8,
        }
    }

    /// Activated and ready for motion commands.
    pub fn ready(&self) -> bool {
        self.activated && self.activation == Activation::Complete && self.fault == 0
    }
}

/// What a gFLT code means (the manual's fault table).
pub fn fault_text(code: u8) -> &'static str {
    match code {
        0x00 => "no fault",
        0x05 => "action delayed: the activation must be completed first",
        0x07 => "the activation bit must be set before an action",
        0x08 => "maximum operating temperature exceeded: let it cool down",
        0x09 => "no communication for at least 1 second",
        0x0A => "under minimum operating voltage",
        0x0B => "automatic release in progress",
        0x0C => "internal fault: contact Robotiq",
        0x0D => "activation fault: check that nothing blocks the fingers",
        0x0E => "overcurrent triggered",
        0x0F => "automatic release completed",
        _ => "reserved fault code",
    }
}

/// What the executor's state says of its gripper (`JointState::gripper_fault`): a gFLT
/// code with its meaning, or the driver's own findings; `None` when there is no fault.
pub fn state_fault_text(code: u32) -> Option<String> {
    match code {
        0 => None,
        cell_ipc::GRIPPER_ACTIVATION_FAILED => {
            Some("the gripper's activation did not complete".into())
        }
        cell_ipc::GRIPPER_NOT_ACTIVATED => {
            Some("the gripper is no longer activated (power-cycled?)".into())
        }
        c if c <= 0x0F => Some(format!("gripper fault {c:#04x}: {}", fault_text(c as u8))),
        c => Some(format!("gripper fault {c:#x} (unknown)")),
    }
}

/// Whether a gFLT code stops the gripper (a major fault, cleared by a new activation)
/// rather than reporting a passing condition.
pub fn fault_is_major(code: u8) -> bool {
    matches!(code, 0x08 | 0x0A | 0x0B | 0x0C | 0x0D | 0x0E | 0x0F)
}

/// Jaw opening ↔ position register, linear between the positions the fingers report
/// fully open and fully closed after activation (each gripper's own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    /// gPO with the fingers fully open, and fully closed.
    pub open_position: u8,
    pub closed_position: u8,
    /// The opening between the pads fully open (m): 0.085 for the 2F-85.
    pub stroke_m: f64,
}

impl Stroke {
    /// A 2F-85 before calibration: open at 0, closed at 230 (about 0.37 mm per count over
    /// the 85 mm stroke); the driver replaces both with what its gripper reports.
    pub const NOMINAL_2F85: Stroke = Stroke {
        open_position: 0,
        closed_position: 230,
        stroke_m: 0.085,
    };

    fn counts(&self) -> f64 {
        (f64::from(self.closed_position) - f64::from(self.open_position)).max(1.0)
    }

    /// The opening (m) at position `p`, within 0 and the stroke.
    pub fn width_m(&self, p: u8) -> f64 {
        let closed_by = (f64::from(p) - f64::from(self.open_position)) / self.counts();
        (self.stroke_m * (1.0 - closed_by)).clamp(0.0, self.stroke_m)
    }

    /// The position request for an opening of `width_m` (nearest count, within the
    /// calibrated range).
    pub fn position(&self, width_m: f64) -> u8 {
        let w = if width_m.is_finite() {
            width_m.clamp(0.0, self.stroke_m)
        } else {
            self.stroke_m
        };
        let p = f64::from(self.open_position) + (1.0 - w / self.stroke_m) * self.counts();
        p.round().clamp(0.0, 255.0) as u8
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_and_status_round_trip_through_their_registers() {
        let request = ActionRequest {
            activate: true,
            go_to: true,
            position: 0xFF,
            speed: 0xFF,
            force: 0xFF,
            ..ActionRequest::default()
        };
        // The manual's "close with full speed and force": 09 00 00 FF FF FF.
        assert_eq!(request.to_registers(), [0x0900, 0x00FF, 0xFFFF]);
        assert_eq!(
            ActionRequest::from_registers(request.to_registers()),
            request
        );
        // Status byte 0xB9: activated, going, activation complete, stopped on an object
        // while closing (the manual's example of a part gripped).
        let status = Status::from_registers([0xB900, 0x00FF, 0xBD00]);
        assert!(status.activated && status.going && status.ready());
        assert_eq!(status.activation, Activation::Complete);
        assert_eq!(status.object, Object::ContactClosing);
        assert_eq!((status.position_request, status.position), (0xFF, 0xBD));
        assert_eq!(Status::from_registers(status.to_registers()), status);
        let faulted = Status::from_registers([0x3100, 0x0E00, 0x0000]);
        assert_eq!(faulted.fault, 0x0E);
        assert!(!faulted.ready() && fault_is_major(faulted.fault));
        assert_eq!(fault_text(0x0E), "overcurrent triggered");
    }

    #[test]
    fn every_register_value_decodes_and_the_meaningful_bits_come_back() {
        for r0 in (0..=u16::MAX).step_by(97) {
            let regs = [r0, r0.rotate_left(5), r0.rotate_left(11)];
            let status = Status::from_registers(regs);
            assert_eq!(Status::from_registers(status.to_registers()), status);
            let request = ActionRequest::from_registers(regs);
            assert_eq!(
                ActionRequest::from_registers(request.to_registers()),
                request
            );
        }
    }

    #[test]
    fn the_stroke_maps_width_to_position_and_back_within_a_count() {
        let stroke = Stroke {
            open_position: 3,
            closed_position: 229,
            stroke_m: 0.085,
        };
        assert_eq!(stroke.position(0.085), 3);
        assert_eq!(stroke.position(0.0), 229);
        assert_eq!(stroke.position(f64::NAN), 3);
        let per_count = 0.085 / 226.0;
        for k in 0..=100 {
            let w = 0.085 * f64::from(k) / 100.0;
            let back = stroke.width_m(stroke.position(w));
            assert!((back - w).abs() <= per_count / 2.0 + 1e-12, "{w} → {back}");
        }
        assert_eq!(stroke.width_m(255), 0.0);
        assert_eq!(stroke.width_m(0), 0.085);
    }
}

#[cfg(test)]
mod state_fault_tests {
    use super::state_fault_text;

    #[test]
    fn the_states_fault_codes_read_as_words() {
        assert_eq!(state_fault_text(0), None);
        assert_eq!(
            state_fault_text(0x0E).as_deref(),
            Some("gripper fault 0x0e: overcurrent triggered")
        );
        assert!(
            state_fault_text(cell_ipc::GRIPPER_ACTIVATION_FAILED)
                .is_some_and(|t| t.contains("activation did not complete"))
        );
        assert!(
            state_fault_text(cell_ipc::GRIPPER_NOT_ACTIVATED)
                .is_some_and(|t| t.contains("no longer activated"))
        );
        assert!(state_fault_text(0x777).is_some_and(|t| t.contains("unknown")));
    }
}
