//! STL and OBJ files in and out (metres).

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use nalgebra::Point3;

use super::ObjectError;
use crate::geometry::TriMesh;

/// Vertices closer than this are one vertex (m).
const WELD_TOLERANCE_M: f64 = 1e-9;

/// A coordinate stored as f32 (STL always, OBJ as tobj reads it) taken as the decimal it
/// stands for: the shortest decimal that rounds to it, read as f64. `0.03` written by
/// `export-mesh` reads back as the f64 `0.03`, not `0.029999999329…`, so an exported
/// part gives the same geometry as the built-in one to the last bits.
fn coordinate(v: f32) -> f64 {
    let mut text = [0u8; 32];
    let mut cursor = std::io::Cursor::new(&mut text[..]);
    // `{:e}` prints the shortest decimal that reads back as `v`; 32 bytes hold any f32.
    if std::io::Write::write_fmt(&mut cursor, format_args!("{v:e}")).is_err() {
        return f64::from(v);
    }
    let len = cursor.position() as usize;
    std::str::from_utf8(&text[..len])
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(f64::from(v))
}

/// Reads an `.stl` (binary or ASCII) or `.obj` file as a triangle mesh.
pub fn read(path: &Path) -> Result<TriMesh, ObjectError> {
    let fail = |detail: String| ObjectError::Read {
        path: path.display().to_string(),
        detail,
    };
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let corners: Vec<[Point3<f64>; 3]> = if extension == "stl" {
        let file = File::open(path).map_err(|e| fail(e.to_string()))?;
        let mesh = stl_io::read_stl(&mut BufReader::new(file)).map_err(|e| fail(e.to_string()))?;
        let point = |i: usize| {
            let v = mesh.vertices[i].0;
            Point3::new(coordinate(v[0]), coordinate(v[1]), coordinate(v[2]))
        };
        mesh.faces.iter().map(|f| f.vertices.map(point)).collect()
    } else {
        let options = tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ..Default::default()
        };
        let (models, _) = tobj::load_obj(path, &options).map_err(|e| fail(e.to_string()))?;
        let mut corners = Vec::new();
        for model in &models {
            let m = &model.mesh;
            let point = |i: u32| {
                let k = 3 * i as usize;
                Point3::new(
                    coordinate(m.positions[k]),
                    coordinate(m.positions[k + 1]),
                    coordinate(m.positions[k + 2]),
                )
            };
            for tri in m.indices.chunks_exact(3) {
                corners.push([point(tri[0]), point(tri[1]), point(tri[2])]);
            }
        }
        corners
    };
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
