//! Why a part cannot be used: an unknown name, an unreadable or unusable mesh file, a
//! scale out of range. Raised by [`super::ObjectModel::load`] and [`super::mesh_file`].

use crate::geometry::MeshError;

/// Why an object cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ObjectError {
    #[error("unknown object `{name}`: use one of {known} or a path to an .stl or .obj file")]
    Unknown { name: String, known: String },
    #[error("cannot read mesh file `{path}`: {detail}")]
    Read { path: String, detail: String },
    #[error("mesh file `{path}` is not a usable part: {error}")]
    BadMesh { path: String, error: MeshError },
    #[error(
        "mesh file `{path}` has {triangles} triangles; the planner takes up to {max} (placements and grasps need no finer surface): simplify it first, e.g. with MeshLab's Quadric Edge Collapse Decimation or Blender's Decimate modifier"
    )]
    TooLarge {
        path: String,
        triangles: usize,
        max: usize,
    },
    #[error(
        "scale {scale} is outside 0.001 … 1000 (1.0 = 100 %; 0.001 reads a file in millimetres as metres)"
    )]
    BadScale { scale: f64 },
}
