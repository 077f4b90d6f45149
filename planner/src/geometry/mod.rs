//! Exact geometry of parts, in f64 and in the object frame.
//!
//! - [`TriMesh`]: a closed, outward-oriented triangle mesh with its solid mass properties
//!   ([`TriMesh::volume`], [`TriMesh::center_of_mass`]) and watertightness checks
//!   ([`TriMesh::validate_closed`]).
//! - [`BoxUnion`]: a union of axis-aligned boxes (the paper's 3 cm cube models, the pot
//!   lid) with its exact boundary mesh.
//! - [`Face`] / [`faces`]: coplanar facet groups of a mesh, the surfaces grasps and the
//!   pin touch.
//! - [`ConvexHull`]: hull facets merged by plane, their polygons and edges (for planar
//!   and pin placements).
//! - [`surface_samples`]: PCA-grid samples on each face, away from its border (§III-A.1).
//! - [`polygon`]: small 2D helpers (convex hull, containment, distance to a border).

mod boxes;
mod faces;
mod hull;
mod mesh;
pub mod polygon;
mod sampling;

pub use boxes::BoxUnion;
pub use faces::{Face, faces};
pub use hull::{ConvexHull, HullFacet};
pub use mesh::{MeshError, TriMesh};

pub use sampling::{SurfaceSample, surface_samples};
