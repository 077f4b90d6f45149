//! A mesh file's triangles (STL binary or ASCII, OBJ), in the file's units.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

/// Why a mesh file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MeshReadError {
    #[error("cannot read mesh file `{path}`: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("cannot read mesh file `{path}` as OBJ: {source}")]
    Obj {
        path: String,
        source: tobj::LoadError,
    },
    #[error("mesh file `{path}` is neither .stl nor .obj")]
    Extension { path: String },
}

/// A coordinate stored as f32 (STL always, OBJ as tobj reads it) taken as the decimal it
/// stands for: the shortest decimal that rounds to it, read as f64. `0.03` written as f32
/// reads back as the f64 `0.03`, not `0.029999999329…`, so an exported part gives the
/// same geometry as the built-in one to the last bits.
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

/// The triangles of an `.stl` or `.obj` file, each as its three corners.
pub fn read_mesh_corners(path: &Path) -> Result<Vec<[[f64; 3]; 3]>, MeshReadError> {
    let shown = || path.display().to_string();
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let point = |v: [f32; 3]| v.map(coordinate);
    match extension.as_str() {
        "stl" => {
            let io = |source| MeshReadError::Io {
                path: shown(),
                source,
            };
            let file = File::open(path).map_err(io)?;
            let mesh = stl_io::read_stl(&mut BufReader::new(file)).map_err(io)?;
            Ok(mesh
                .faces
                .iter()
                .map(|f| f.vertices.map(|i| point(mesh.vertices[i].0)))
                .collect())
        }
        "obj" => {
            let options = tobj::LoadOptions {
                triangulate: true,
                single_index: true,
                ..Default::default()
            };
            let (models, _) =
                tobj::load_obj(path, &options).map_err(|source| MeshReadError::Obj {
                    path: shown(),
                    source,
                })?;
            let mut corners = Vec::new();
            for model in &models {
                let m = &model.mesh;
                let vertex = |i: u32| {
                    let k = 3 * i as usize;
                    point([m.positions[k], m.positions[k + 1], m.positions[k + 2]])
                };
                for tri in m.indices.chunks_exact(3) {
                    corners.push([vertex(tri[0]), vertex(tri[1]), vertex(tri[2])]);
                }
            }
            Ok(corners)
        }
        _ => Err(MeshReadError::Extension { path: shown() }),
    }
}
