//! The paper's models (DESIGN §5): unions of 30 mm cubes, and the pot lid `1t1p`. Their
//! boxes live in [`cell_sim::part::catalogue`], which the physics world builds the same
//! parts from; here they become box unions with exact boundary meshes.

use nalgebra::Point3;

use crate::geometry::BoxUnion;

pub use cell_sim::part::catalogue::{CUBE_M, NAMES};

/// The box union of a built-in object, `None` for other names.
pub fn boxes(name: &str) -> Option<BoxUnion> {
    let boxes = cell_sim::part::catalogue::boxes(name)?;
    Some(BoxUnion {
        boxes: boxes
            .into_iter()
            .map(|(lo, hi)| (Point3::from(lo), Point3::from(hi)))
            .collect(),
    })
}
