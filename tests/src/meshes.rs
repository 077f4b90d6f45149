//! Meshes generated for tests and benches: a UV sphere of about any triangle count, as a
//! CAD tool would tessellate a ball, written as binary STL.

use std::io::Write;
use std::path::Path;

/// Writes a sphere of `radius_m` with about `triangles` triangles (at least 8) as binary
/// STL at `path`; returns the exact count.
pub fn write_sphere_stl(path: &Path, triangles: usize, radius_m: f64) -> std::io::Result<usize> {
    // 2·lon·(lat − 1) triangles with lon = 2·lat.
    let lat = ((triangles as f64 / 4.0).sqrt().round() as usize).max(2);
    let lon = 2 * lat;
    let point = |i: usize, j: usize| -> [f32; 3] {
        let theta = std::f64::consts::PI * i as f64 / lat as f64;
        let phi = std::f64::consts::TAU * (j % lon) as f64 / lon as f64;
        [
            (radius_m * theta.sin() * phi.cos()) as f32,
            (radius_m * theta.sin() * phi.sin()) as f32,
            (radius_m * theta.cos()) as f32,
        ]
    };
    let mut faces: Vec<[[f32; 3]; 3]> = Vec::with_capacity(2 * lon * (lat - 1));
    for j in 0..lon {
        // Counter-clockwise seen from outside: rings run from the north pole (i = 0) south.
        faces.push([point(0, j), point(1, j), point(1, j + 1)]);
        for i in 1..lat - 1 {
            let (a, b, c, d) = (
                point(i, j),
                point(i + 1, j),
                point(i + 1, j + 1),
                point(i, j + 1),
            );
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
        faces.push([point(lat - 1, j), point(lat, j), point(lat - 1, j + 1)]);
    }
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    out.write_all(&[0u8; 80])?;
    out.write_all(&(faces.len() as u32).to_le_bytes())?;
    for face in &faces {
        out.write_all(&[0u8; 12])?;
        for v in face {
            for c in v {
                out.write_all(&c.to_le_bytes())?;
            }
        }
        out.write_all(&[0u8; 2])?;
    }
    out.flush()?;
    Ok(faces.len())
}
