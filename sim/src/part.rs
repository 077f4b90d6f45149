//! The part as a rigid body sees it: convex pieces in the object frame.
//!
//! - [`PartShape::load`]: a built-in name (an exact compound of its boxes) or an `.stl` /
//!   `.obj` file (a convex decomposition, with its volume error stated), scaled about the
//!   centre of mass as the planner scales it.
//! - [`catalogue`]: the built-in parts' boxes (DESIGN §5), which the planner's object
//!   library builds its meshes from too.
//! - [`read_mesh_corners`]: a mesh file's triangles, as the planner also reads them.

pub mod catalogue;
mod mesh_file;

pub use mesh_file::{MeshReadError, read_mesh_corners};

use std::collections::HashMap;

use nalgebra::{Point3, Vector3};
use rapier3d::parry::transformation::vhacd::{VHACD, VHACDParameters};
use rapier3d::prelude::Vector;

/// One convex piece of a part, in the object frame (m).
#[derive(Debug, Clone, PartialEq)]
pub enum Piece {
    Box {
        center: Vector3<f64>,
        half_extents: Vector3<f64>,
    },
    Convex {
        points: Vec<Point3<f64>>,
    },
}

/// A part's shape for the physics world.
#[derive(Debug, Clone, PartialEq)]
pub struct PartShape {
    /// The built-in name or the mesh path.
    pub name: String,
    pub scale: f64,
    pub pieces: Vec<Piece>,
    /// Volume of the part's solid (m³).
    pub volume_m3: f64,
    /// Volume of the pieces over the solid's: 1 for an exact compound; a mesh's convex
    /// decomposition fills some concave corners (> 1) or misses thin features (< 1).
    pub decomposition_volume_ratio: f64,
}

/// Why a part cannot be put in the world.
#[derive(Debug, thiserror::Error)]
pub enum PartError {
    #[error("unknown object `{name}`: use one of {known} or a path to an .stl or .obj file")]
    Unknown { name: String, known: String },
    #[error(transparent)]
    Read(#[from] MeshReadError),
    #[error("mesh file `{path}` encloses no volume ({volume_m3:e} m³): it cannot be a part")]
    NoVolume { path: String, volume_m3: f64 },
    #[error("scale {scale} is not a positive number")]
    BadScale { scale: f64 },
}

impl PartShape {
    /// A built-in name or a mesh path at `scale` about the centre of mass.
    pub fn load(spec: &str, scale: f64) -> Result<Self, PartError> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(PartError::BadScale { scale });
        }
        if let Some(boxes) = catalogue::boxes(spec) {
            return Ok(Self::from_boxes(spec, &boxes, scale));
        }
        let is_mesh = [".stl", ".obj"]
            .iter()
            .any(|e| spec.to_ascii_lowercase().ends_with(e));
        if !is_mesh {
            return Err(PartError::Unknown {
                name: spec.to_string(),
                known: catalogue::NAMES.join(", "),
            });
        }
        let corners = read_mesh_corners(std::path::Path::new(spec))?;
        Self::from_triangles(spec, &corners, scale)
    }

    /// The exact compound of non-overlapping boxes (min, max corners), scaled about their
    /// common centre of mass.
    pub fn from_boxes(name: &str, boxes: &[catalogue::Box], scale: f64) -> Self {
        let volume = |(lo, hi): &catalogue::Box| (0..3).map(|a| hi[a] - lo[a]).product::<f64>();
        let centre = |(lo, hi): &catalogue::Box| {
            Vector3::new(lo[0] + hi[0], lo[1] + hi[1], lo[2] + hi[2]) / 2.0
        };
        let total: f64 = boxes.iter().map(volume).sum();
        let com = boxes
            .iter()
            .map(|b| centre(b) * volume(b))
            .sum::<Vector3<f64>>()
            / total;
        let pieces = boxes
            .iter()
            .map(|b| {
                let (lo, hi) = b;
                Piece::Box {
                    center: com + (centre(b) - com) * scale,
                    half_extents: Vector3::new(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2])
                        * (scale / 2.0),
                }
            })
            .collect();
        Self {
            name: name.to_string(),
            scale,
            pieces,
            volume_m3: total * scale.powi(3),
            decomposition_volume_ratio: 1.0,
        }
    }

    /// A closed triangle soup's convex decomposition (V-HACD), scaled about the solid's
    /// centre of mass.
    pub fn from_triangles(
        name: &str,
        corners: &[[[f64; 3]; 3]],
        scale: f64,
    ) -> Result<Self, PartError> {
        let (volume, com) = solid_volume_and_centre(corners);
        if !(volume.is_finite() && volume > 0.0) {
            return Err(PartError::NoVolume {
                path: name.to_string(),
                volume_m3: volume,
            });
        }
        let scaled = |p: &[f64; 3]| com + (Vector3::from(*p) - com) * scale;
        // Weld exactly equal corners: V-HACD voxelises an indexed mesh.
        let mut index: HashMap<[u64; 3], u32> = HashMap::new();
        let mut vertices: Vec<Vector> = Vec::new();
        let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(corners.len());
        for tri in corners {
            triangles.push(tri.map(|c| {
                *index.entry(c.map(f64::to_bits)).or_insert_with(|| {
                    let p = scaled(&c);
                    vertices.push(Vector::new(p.x as f32, p.y as f32, p.z as f32));
                    (vertices.len() - 1) as u32
                })
            }));
        }
        // Robotics-grade fit (parry's guide: concavity 0.001–0.005), finer voxels, and
        // hulls from the exact mesh points rather than a downsampled approximation.
        let params = VHACDParameters {
            resolution: 128,
            concavity: 0.002,
            convex_hull_approximation: false,
            ..VHACDParameters::default()
        };
        let hulls = VHACD::decompose(&params, &vertices, &triangles, false).compute_convex_hulls(1);
        let mut pieces_volume = 0.0;
        let pieces: Vec<Piece> = hulls
            .into_iter()
            .map(|(points, faces)| {
                let points: Vec<Point3<f64>> = points
                    .iter()
                    .map(|v| Point3::new(v.x as f64, v.y as f64, v.z as f64))
                    .collect();
                let soup: Vec<[[f64; 3]; 3]> = faces
                    .iter()
                    .map(|f| f.map(|i| points[i as usize].coords.into()))
                    .collect();
                pieces_volume += solid_volume_and_centre(&soup).0.abs();
                Piece::Convex { points }
            })
            .collect();
        let volume_m3 = volume * scale.powi(3);
        Ok(Self {
            name: name.to_string(),
            scale,
            pieces,
            volume_m3,
            decomposition_volume_ratio: pieces_volume / volume_m3,
        })
    }
}

/// Volume and centre of mass of a closed, outward-wound triangle soup (divergence theorem
/// over tetrahedra from the origin).
fn solid_volume_and_centre(corners: &[[[f64; 3]; 3]]) -> (f64, Vector3<f64>) {
    let mut volume = 0.0;
    let mut moment = Vector3::zeros();
    for [a, b, c] in corners {
        let (a, b, c) = (Vector3::from(*a), Vector3::from(*b), Vector3::from(*c));
        let v = a.dot(&b.cross(&c)) / 6.0;
        volume += v;
        moment += (a + b + c) * (v / 4.0);
    }
    let centre = if volume.abs() > 0.0 {
        moment / volume
    } else {
        Vector3::zeros()
    };
    (volume, centre)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_parts_are_their_boxes_with_the_cubes_volume() {
        let l = PartShape::load("l", 1.0).unwrap();
        assert_eq!(l.pieces.len(), 5);
        assert!((l.volume_m3 - 5.0 * 0.03f64.powi(3)).abs() < 1e-12);
        let big = PartShape::load("l", 1.5).unwrap();
        assert!((big.volume_m3 / l.volume_m3 - 1.5f64.powi(3)).abs() < 1e-9);
        assert!(PartShape::load("no-such-part", 1.0).is_err());
    }

    #[test]
    fn a_cube_mesh_decomposes_into_its_own_volume() {
        // A 30 mm cube as 12 outward-wound triangles.
        let s = 0.03;
        let v = |i: u8| {
            [
                f64::from(i & 1) * s,
                f64::from((i >> 1) & 1) * s,
                f64::from((i >> 2) & 1) * s,
            ]
        };
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let corners: Vec<[[f64; 3]; 3]> = quads
            .iter()
            .flat_map(|q| [[v(q[0]), v(q[1]), v(q[2])], [v(q[0]), v(q[2]), v(q[3])]])
            .collect();
        let cube = PartShape::from_triangles("cube.stl", &corners, 1.0).unwrap();
        assert!((cube.volume_m3 - s.powi(3)).abs() < 1e-12);
        assert!(
            (cube.decomposition_volume_ratio - 1.0).abs() < 0.1,
            "{}",
            cube.decomposition_volume_ratio
        );
    }
}
