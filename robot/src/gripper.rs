//! The Robotiq 2F-85 as boxes (DESIGN §4). Gripper frame = flange frame: z is the approach
//! direction, y the jaw opening direction.

use nalgebra::{Isometry3, Translation3, Vector3};

use cell_config::GripperConfig;

/// One box of the hand model, in the gripper frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperBox {
    pub center_m: Vector3<f64>,
    pub half_extents_m: Vector3<f64>,
}

impl GripperBox {
    /// The box's pose (axis-aligned in the gripper frame).
    pub fn pose(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.center_m), Default::default())
    }
}

/// The hand model, parameterised by the jaw opening.
#[derive(Debug, Clone, PartialEq)]
pub struct GripperModel {
    pub config: GripperConfig,
}

impl GripperModel {
    pub fn new(config: GripperConfig) -> Self {
        Self { config }
    }

    /// The grasp centre (TCP) in the flange frame.
    pub fn tcp(&self) -> Isometry3<f64> {
        Isometry3::translation(0.0, 0.0, self.config.tcp_offset_m)
    }

    /// Largest opening (m).
    pub fn stroke_m(&self) -> f64 {
        self.config.stroke_m
    }

    /// Palm, two fingers and two pads for jaw opening `width_m` (clamped to the stroke).
    pub fn boxes(&self, width_m: f64) -> [GripperBox; 5] {
        let c = &self.config;
        let half_width = width_m.clamp(0.0, c.stroke_m) / 2.0;
        let palm = GripperBox {
            center_m: Vector3::new(0.0, 0.0, c.palm_size_m[2] / 2.0),
            half_extents_m: Vector3::from(c.palm_size_m) / 2.0,
        };
        let pad_y = half_width + c.pad_offset_m;
        let pad_half = Vector3::from(c.pad_size_m) / 2.0;
        let pad = |sign: f64| GripperBox {
            center_m: Vector3::new(0.0, sign * pad_y, c.pad_center_z_m),
            half_extents_m: pad_half,
        };
        // Each finger stands just outside its pad.
        let finger_y = pad_y + pad_half.y + c.finger_thickness_m / 2.0;
        let [z0, z1] = c.finger_z_range_m;
        let finger = |sign: f64| GripperBox {
            center_m: Vector3::new(0.0, sign * finger_y, (z0 + z1) / 2.0),
            half_extents_m: Vector3::new(
                c.finger_width_m / 2.0,
                c.finger_thickness_m / 2.0,
                (z1 - z0) / 2.0,
            ),
        };
        [palm, finger(1.0), finger(-1.0), pad(1.0), pad(-1.0)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pads_touch_a_part_of_the_opening_width() {
        let gripper = GripperModel::new(GripperConfig::default());
        let boxes = gripper.boxes(0.04);
        let inner_face = boxes[3].center_m.y - boxes[3].half_extents_m.y;
        // Pad inner faces sit at ±w/2 (3.2 mm offset vs 3.175 mm half thickness).
        assert!((inner_face - 0.02).abs() < 1e-4, "{inner_face}");
        assert_eq!(boxes[3].center_m.y, -boxes[4].center_m.y);
    }

    #[test]
    fn opening_is_clamped_to_the_stroke() {
        let gripper = GripperModel::new(GripperConfig::default());
        assert_eq!(gripper.boxes(0.5), gripper.boxes(0.085));
    }
}
