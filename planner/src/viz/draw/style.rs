//! How the planner's drawings look: colours, sizes and entity names.

use nalgebra::Point3;

use crate::placement::PlacementKind;

pub(super) const TABLE: [u8; 4] = [200, 200, 190, 255];
pub(super) const PIN: [u8; 4] = [60, 60, 70, 255];
pub(super) const GRID: [u8; 4] = [150, 150, 150, 255];
pub(super) const PART: [u8; 4] = [90, 140, 220, 255];
pub(super) const GHOST: [u8; 4] = [90, 140, 220, 90];
pub(super) const PLANAR: [u8; 4] = [80, 170, 80, 255];
pub(super) const PIN_NODE: [u8; 4] = [60, 110, 220, 255];
pub(super) const GRASP: [u8; 4] = [40, 170, 60, 255];
pub(super) const CHOSEN: [u8; 4] = [230, 60, 40, 255];
/// Length of the approach segment of a drawn hand (m).
pub(super) const HAND_M: f32 = 0.04;

pub(super) fn point(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

pub(super) fn node_name(kind: PlacementKind, index: usize) -> String {
    match kind {
        PlacementKind::Planar => format!("P{index}"),
        PlacementKind::Pin => format!("Q{index}"),
    }
}
