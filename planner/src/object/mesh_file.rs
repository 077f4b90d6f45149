//! STL and OBJ files in and out (metres).

use std::fs::File;
use std::path::Path;

use nalgebra::Point3;

use super::error::ObjectError;
use crate::geometry::TriMesh;

/// Vertices closer than this are one vertex (m).
const WELD_TOLERANCE_M: f64 = 1e-9;

/// Reads an `.stl` (binary or ASCII) or `.obj` file as a triangle mesh.
pub fn read(path: &Path) -> Result<TriMesh, ObjectError> {
    let corners = cell_sim::part::read_mesh_corners(path).map_err(|e| ObjectError::Read {
        path: path.display().to_string(),
        detail: e.to_string(),
    })?;
    let corners: Vec<[Point3<f64>; 3]> = corners.iter().map(|tri| tri.map(Point3::from)).collect();
    Ok(TriMesh::from_triangle_soup(&corners, WELD_TOLERANCE_M))
}

/// Writes `mesh` as a binary STL.
pub fn write_stl(mesh: &TriMesh, path: &Path) -> std::io::Result<()> {
    let to_f32 = |p: &Point3<f64>| stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32]);
    let triangles: Vec<stl_io::Triangle> = (0..mesh.triangles.len())
        .map(|t| {
            let n = mesh.normal(t);
            stl_io::Triangle {
                normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]),
                vertices: mesh.corners(t).map(|p| to_f32(&p)),
            }
        })
        .collect();
    let mut file = File::create(path)?;
    stl_io::write_stl(&mut file, triangles.iter())
}
