//! Stable placements of a part on the table (paper §III-A, DESIGN §6.2–6.3).
//!
//! - [`planar_placements`]: resting on a convex hull facet, stable when the centre of mass
//!   projects inside the facet with margin d/h ≥ the configured stability margin.
//! - [`pin_placements`]: resting on a hull edge and leaning on the support pin's tip
//!   (§III-A.2), one per hull edge: the valid one with the highest centre of mass.
//! - [`check_placement`]: a placement set in a physics world, under the planner's model
//!   and the cell's: how far it drifts.
//!
//! A placement's `pose` maps object-frame points into the *table frame*: table plane
//! z = 0, z up, and the placement spot at the origin (the centre of mass's projection
//! for planar placements, the pin base for pin placements).

mod physics;
mod pin;
mod planar;
mod verdict_cache;

pub use physics::{
    PhysicsCheck, PhysicsModels, check_placement, holds_when_disturbed, keep_robust,
};
pub use pin::{LeanChoice, PinParameters, pin_placements};
pub use planar::planar_placements;

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// How a placement is supported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlacementKind {
    Planar,
    Pin,
}

impl PlacementKind {
    pub fn name(self) -> &'static str {
        match self {
            PlacementKind::Planar => "planar",
            PlacementKind::Pin => "pin",
        }
    }
}

/// One stable way for the part to rest.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// Index within its kind's list.
    pub id: usize,
    pub kind: PlacementKind,
    /// Object frame → table frame.
    pub pose: Isometry3<f64>,
    /// Centre of mass in the table frame.
    pub com: Point3<f64>,
    /// Support points in the table frame: planar, the support polygon's corners; pin, the
    /// edge's two end points then the pin tip.
    pub contacts: Vec<Point3<f64>>,
    /// Pin base and tip in the table frame (pin placements only).
    pub pin: Option<(Point3<f64>, Point3<f64>)>,
    /// d/h: distance of the centre of mass's projection to the support polygon's border
    /// over the centre of mass's height.
    pub stability_margin: f64,
}

/// The rotation taking `up` (object frame) to table +z and `forward` (object frame,
/// perpendicular to `up`) to table +x.
pub(crate) fn table_rotation(up: &Vector3<f64>, forward: &Vector3<f64>) -> UnitQuaternion<f64> {
    let z = up.normalize();
    let x = (forward - z * forward.dot(&z)).normalize();
    let y = z.cross(&x);
    // Rows are the table axes expressed in the object frame.
    let m = nalgebra::Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// The placement pose: rotate by `rotation` about `origin` (object frame), which lands at
/// the table origin.
pub(crate) fn placement_pose(
    rotation: UnitQuaternion<f64>,
    origin: &Point3<f64>,
) -> Isometry3<f64> {
    let t = rotation * (-origin.coords);
    Isometry3::from_parts(Translation3::from(t), rotation)
}

#[cfg(test)]
mod tests;
