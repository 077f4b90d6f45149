//! Parts the cell handles: the paper's eight models and user meshes.
//!
//! - [`ObjectModel::load`]: a built-in name (`l el 3t 3ts 3t2s cross t 1t1p`) or a path to an
//!   `.stl` / `.obj` file, at a scale about the centre of mass.
//! - [`catalogue`]: the built-in models as box unions (DESIGN §5).
//! - [`mesh_file`]: reading and writing mesh files, rejecting open or degenerate meshes.
//!
//! Everything is in the object frame: the frame the mesh is defined in (`export-mesh`
//! writes exactly this mesh).

pub mod catalogue;
mod error;
pub mod mesh_file;

use std::path::Path;

use nalgebra::Point3;

use crate::collision::SolidShape;
use crate::geometry::{ConvexHull, Face, MeshError, TriMesh, faces};
pub use error::ObjectError;

/// A part with everything the planner derives from its shape.
#[derive(Clone)]
pub struct ObjectModel {
    /// Built-in name or the file path it came from.
    pub name: String,
    pub scale: f64,
    pub mesh: TriMesh,
    pub volume_m3: f64,
    /// Centre of mass of the uniform-density solid.
    pub com: Point3<f64>,
    pub faces: Vec<Face>,
    pub hull: ConvexHull,
    pub solid: SolidShape,
}

impl std::fmt::Debug for ObjectModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObjectModel")
            .field("name", &self.name)
            .field("scale", &self.scale)
            .field("triangles", &self.mesh.triangles.len())
            .field("faces", &self.faces.len())
            .field("hull_facets", &self.hull.facets.len())
            .finish()
    }
}

/// The most triangles a mesh file may have. A 330k-triangle sphere gets its planar
/// placements in 8–14 s here (BENCHMARKS.md); past this size the wait runs to minutes and
/// gigabytes for no better placement or grasp, so the file is refused with advice.
pub const MAX_TRIANGLES: usize = 500_000;

/// Scales a part may be loaded at: wide enough for a mesh in millimetres (0.001); the
/// part's size check (5 mm … 1 m) is what bounds the result.
pub const SCALE_RANGE: (f64, f64) = (0.001, 1000.0);

impl ObjectModel {
    /// A built-in name or a mesh path, scaled about its centre of mass.
    pub fn load(spec: &str, scale: f64) -> Result<Self, ObjectError> {
        Self::load_up_to(spec, scale, MAX_TRIANGLES)
    }

    /// [`load`](Self::load) with another triangle limit (benchmarks past the limit).
    pub fn load_up_to(spec: &str, scale: f64, max_triangles: usize) -> Result<Self, ObjectError> {
        if !(scale.is_finite() && (SCALE_RANGE.0..=SCALE_RANGE.1).contains(&scale)) {
            return Err(ObjectError::BadScale { scale });
        }
        if let Some(boxes) = catalogue::boxes(spec) {
            let mesh = boxes.boundary_mesh();
            let com = mesh.center_of_mass();
            let at = |p: &Point3<f64>| com + (p - com) * scale;
            let scaled: Vec<_> = boxes
                .boxes
                .iter()
                .map(|(lo, hi)| (at(lo), at(hi)))
                .collect();
            return Self::build(spec, scale, mesh.scaled(scale, &com), &scaled).map_err(|error| {
                ObjectError::BadMesh {
                    path: spec.to_string(),
                    error,
                }
            });
        }
        let path = Path::new(spec);
        let is_mesh_file = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("stl") || e.eq_ignore_ascii_case("obj"));
        if !is_mesh_file {
            return Err(ObjectError::Unknown {
                name: spec.to_string(),
                known: catalogue::NAMES.join(", "),
            });
        }
        let mut mesh = mesh_file::read(path)?;
        if mesh.triangles.len() > max_triangles {
            return Err(ObjectError::TooLarge {
                path: spec.to_string(),
                triangles: mesh.triangles.len(),
                max: max_triangles,
            });
        }
        let bad = |error| ObjectError::BadMesh {
            path: spec.to_string(),
            error,
        };
        match mesh.validate_closed() {
            // The size that counts is the scaled one (a file in millimetres at 0.001).
            Err(MeshError::AbsurdSize { .. }) if scale != 1.0 => {}
            other => other.map_err(bad)?,
        }
        let com = mesh.center_of_mass();
        Self::build(spec, scale, mesh.scaled(scale, &com), &[]).map_err(bad)
    }

    /// A built-in part and a user's mesh take the same path from here: the solid is the
    /// closed mesh's own, so the same shape gives the same placements and grasps. A
    /// built-in part also gives its `boxes` (the union its mesh bounds, scaled as it is),
    /// which answer the same queries faster.
    fn build(
        name: &str,
        scale: f64,
        mut mesh: TriMesh,
        boxes: &[(Point3<f64>, Point3<f64>)],
    ) -> Result<Self, MeshError> {
        mesh.validate_closed()?;
        let solid = if boxes.is_empty() {
            SolidShape::from_closed_mesh(&mesh.vertices, &mesh.triangles)
        } else {
            SolidShape::from_box_union(&mesh.vertices, &mesh.triangles, boxes)
        }
        .ok_or(MeshError::Empty)?;
        let volume_m3 = mesh.volume();
        let com = mesh.center_of_mass();
        let faces = faces(&mesh);
        let hull = ConvexHull::of(&mesh).ok_or(MeshError::NoVolume { volume: volume_m3 })?;
        Ok(Self {
            name: name.to_string(),
            scale,
            mesh,
            volume_m3,
            com,
            faces,
            hull,
            solid,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_is_closed_with_the_volume_of_its_cubes() {
        let cube = 0.03f64.powi(3);
        for (name, cubes) in [
            ("l", 5),
            ("el", 7),
            ("3t", 9),
            ("3ts", 11),
            ("3t2s", 13),
            ("cross", 7),
            ("t", 5),
        ] {
            let object = ObjectModel::load(name, 1.0).unwrap();
            assert!(
                (object.volume_m3 - cubes as f64 * cube).abs() < 1e-15,
                "{name}: {}",
                object.volume_m3
            );
        }
        let lid = ObjectModel::load("1t1p", 1.0).unwrap();
        let expected = 0.12 * 0.12 * 0.015 + 0.02 * 0.02 * 0.025 + 0.06 * 0.02 * 0.015;
        assert!((lid.volume_m3 - expected).abs() < 1e-15);
        // Plate-heavy: the centre of mass sits low, on the axis.
        assert!(
            lid.com.x.abs() < 1e-12
                && lid.com.y.abs() < 1e-12
                && (lid.com.z - 0.011270).abs() < 1e-5,
            "{}",
            lid.com
        );
    }

    #[test]
    fn scaling_keeps_the_centre_of_mass_and_scales_volume_cubically() {
        let a = ObjectModel::load("3t", 1.0).unwrap();
        let b = ObjectModel::load("3t", 1.5).unwrap();
        assert!((b.com - a.com).norm() < 1e-12);
        assert!((b.volume_m3 / a.volume_m3 - 1.5f64.powi(3)).abs() < 1e-9);
    }

    #[test]
    fn unknown_names_list_the_choices() {
        let e = ObjectModel::load("teapot", 1.0).unwrap_err().to_string();
        assert!(
            e.contains("unknown object `teapot`") && e.contains("3t2s") && e.contains(".stl"),
            "{e}"
        );
        assert!(ObjectModel::load("l", 0.0).is_err());
    }
}

#[cfg(test)]
mod file_tests {
    use super::*;
    use crate::geometry::BoxUnion;
    use crate::placement::planar_placements;

    fn temp_stl(name: &str, mesh: &TriMesh) -> std::path::PathBuf {
        let path =
            std::env::temp_dir().join(format!("cell-planner-{}-{name}.stl", std::process::id()));
        mesh_file::write_stl(mesh, &path).unwrap();
        path
    }

    #[test]
    fn a_30mm_cube_from_stl_has_six_planar_placements() {
        let cube = BoxUnion::from_cells(&[[0, 0, 0]], 0.03).boundary_mesh();
        let path = temp_stl("cube", &cube);
        let object = ObjectModel::load(path.to_str().unwrap(), 1.0).unwrap();
        assert_eq!(planar_placements(&object, 0.1).len(), 6);
        assert!((object.volume_m3 - 2.7e-5).abs() < 1e-11);
        std::fs::remove_file(path).unwrap();
    }

    #[test]
    fn an_open_mesh_is_rejected_with_the_reason() {
        let mut cube = BoxUnion::from_cells(&[[0, 0, 0]], 0.03).boundary_mesh();
        cube.triangles.pop();
        let path = temp_stl("open", &cube);
        let e = ObjectModel::load(path.to_str().unwrap(), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not closed") && e.contains("watertight"), "{e}");
        std::fs::remove_file(path).unwrap();
    }

    #[test]
    fn a_mesh_in_millimetres_is_rejected_with_a_hint() {
        let huge = BoxUnion::from_cells(&[[0, 0, 0]], 30.0).boundary_mesh();
        let path = temp_stl("huge", &huge);
        let e = ObjectModel::load(path.to_str().unwrap(), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("millimetres"), "{e}");
        std::fs::remove_file(path).unwrap();
    }

    #[test]
    fn two_separate_cubes_in_one_file_are_refused_as_more_than_one_part() {
        // Cells (0,0,0) and (2,0,0): a 30 mm gap between them.
        let two = BoxUnion::from_cells(&[[0, 0, 0], [2, 0, 0]], 0.03).boundary_mesh();
        let path = temp_stl("two", &two);
        let e = ObjectModel::load(path.to_str().unwrap(), 1.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("2 separate pieces") && e.contains("12 of its 24"),
            "{e}"
        );
        std::fs::remove_file(path).unwrap();
        // The same two cubes joined by a third are one part.
        let joined = BoxUnion::from_cells(&[[0, 0, 0], [1, 0, 0], [2, 0, 0]], 0.03);
        assert!(joined.boundary_mesh().validate_closed().is_ok());
    }

    #[test]
    fn a_mesh_past_the_triangle_limit_is_refused_with_advice() {
        let cube = BoxUnion::from_cells(&[[0, 0, 0]], 0.03).boundary_mesh();
        let path = temp_stl("limit", &cube);
        let spec = path.to_str().unwrap();
        let e = ObjectModel::load_up_to(spec, 1.0, 11)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("12 triangles") && e.contains("up to 11") && e.contains("Decimat"),
            "{e}"
        );
        assert!(ObjectModel::load_up_to(spec, 1.0, 12).is_ok());
        std::fs::remove_file(path).unwrap();
    }

    #[test]
    fn a_missing_file_names_the_path() {
        let e = ObjectModel::load("/nonexistent/part.obj", 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/part.obj"), "{e}");
    }
}
