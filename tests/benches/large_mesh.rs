//! Large user meshes: load time, planar placement time and memory against triangle count,
//! for UV spheres of 20k, 200k, 330k (a typical CAD export) and 2M triangles, with the
//! built-in `l` (36 triangles) as the baseline of the same run.
//!
//! In process, sizes in increasing order, so the process's peak resident memory after a
//! size is that size's peak. The 2M mesh is past the planner's limit
//! (`MAX_TRIANGLES`): the bench times the refusal a user gets, then the same mesh with the
//! limit lifted. `cargo bench -p cell-tests --bench large_mesh` (LARGE_MESH_SIZES to pick,
//! e.g. `20000,200000`).

use std::time::Instant;

use cell_planner::object::{MAX_TRIANGLES, ObjectModel};
use cell_planner::placement::planar_placements;

/// The process's peak resident set so far (MiB).
fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// (load s, placements s, count) for `spec` under `limit`.
fn time(spec: &str, limit: usize) -> Result<(f64, f64, usize), String> {
    let t = Instant::now();
    let object = ObjectModel::load_up_to(spec, 1.0, limit).map_err(|e| e.to_string())?;
    let load = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let placements = planar_placements(&object, 0.1);
    Ok((load, t.elapsed().as_secs_f64(), placements.len()))
}

fn main() {
    let sizes: Vec<usize> = std::env::var("LARGE_MESH_SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|v| v.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![20_000, 200_000, 330_000, 2_000_000]);
    let dir = cell_tests::scratch_dir("large-mesh-bench");
    let (base_load, base_place, base_count) = time("l", MAX_TRIANGLES).expect("the built-in l");
    println!(
        "baseline: built-in l, 36 triangles: load {:.2} ms, planar placements {:.3} ms ({base_count}), peak RSS {:.0} MiB",
        base_load * 1e3,
        base_place * 1e3,
        peak_rss_mib()
    );
    println!(
        "{:>10} {:>9} {:>11} {:>8} {:>13} {:>9}",
        "triangles", "load s", "placements s", "total s", "vs baseline", "peak MiB"
    );
    for target in sizes {
        let path = dir.join(format!("sphere-{target}.stl"));
        let count =
            cell_tests::meshes::write_sphere_stl(&path, target, 0.05).expect("writing the sphere");
        let spec = path.to_str().expect("a UTF-8 path");
        if count > MAX_TRIANGLES {
            let t = Instant::now();
            match time(spec, MAX_TRIANGLES) {
                Err(e) => println!(
                    "{count:>10} refused in {:.2} s: {}",
                    t.elapsed().as_secs_f64(),
                    e.split(';').next().unwrap_or(&e)
                ),
                Ok(_) => println!("{count:>10} NOT refused past the limit of {MAX_TRIANGLES}"),
            }
        }
        match time(spec, usize::MAX) {
            Ok((load, place, n)) => println!(
                "{count:>10} {load:>9.2} {place:>11.2} {:>8.2} {:>12.0}× {:>9.0}{}",
                load + place,
                (load + place) / (base_load + base_place),
                peak_rss_mib(),
                if n == 0 { "" } else { " (placements found)" }
            ),
            Err(e) => println!("{count:>10} failed: {e}"),
        }
        let _ = std::fs::remove_file(&path);
    }
}
