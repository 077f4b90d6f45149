//! A built-in part and the same shape from a mesh file are one part: `export-mesh`, then
//! loading the file (as written, and re-triangulated) gives the same placements, grasps
//! and usable-grasp sets.

use cell_config::CellConfig;
use cell_config::GripperConfig;
use cell_robot::GripperModel;
use nalgebra::Isometry3;

use super::{PartPlan, PartSettings};
use crate::geometry::TriMesh;
use crate::object::{ObjectModel, catalogue, mesh_file};

const TOLERANCE_M: f64 = 1e-9;

fn poses_agree(a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
    (a.translation.vector - b.translation.vector).norm() < TOLERANCE_M
        && a.rotation.angle_to(&b.rotation) < TOLERANCE_M
}

fn assert_same_part(built_in: &PartPlan, from_file: &PartPlan, what: &str) {
    let counts = |p: &PartPlan| (p.planar.len(), p.pin.len(), p.grasps.len());
    assert_eq!(
        counts(built_in),
        counts(from_file),
        "{what}: planar / pin / grasps"
    );
    for (kind, a, b) in [
        ("planar", &built_in.planar, &from_file.planar),
        ("pin", &built_in.pin, &from_file.pin),
    ] {
        for (p, q) in a.iter().zip(b) {
            assert!(
                poses_agree(&p.pose, &q.pose),
                "{what}: {kind} placement {}",
                p.id
            );
        }
    }
    for (g, h) in built_in.grasps.iter().zip(&from_file.grasps) {
        let close = (g.center - h.center).norm() < TOLERANCE_M
            && (g.approach - h.approach).norm() < TOLERANCE_M
            && (g.jaw_axis - h.jaw_axis).norm() < TOLERANCE_M
            && (g.width_m - h.width_m).abs() < TOLERANCE_M;
        assert!(close, "{what}: grasp {}: {g:?} vs {h:?}", g.id);
    }
    assert_eq!(
        built_in.planar_grasps, from_file.planar_grasps,
        "{what}: planar grasp sets"
    );
    assert_eq!(
        built_in.pin_grasps, from_file.pin_grasps,
        "{what}: pin grasp sets"
    );
}

/// The box union's quads, each split along its other diagonal. Its boundary mesh writes a
/// quad (a, b, c, d) as (a, b, c) and (a, c, d); this writes (b, c, d) and (b, d, a).
fn other_diagonals(mesh: &TriMesh) -> TriMesh {
    let mut out = mesh.clone();
    for (k, pair) in mesh.triangles.chunks_exact(2).enumerate() {
        let ([a, b, c], [a2, c2, d]) = (pair[0], pair[1]);
        assert!(a == a2 && c == c2, "quad {k} is not (a, b, c) + (a, c, d)");
        out.triangles[2 * k] = [b, c, d];
        out.triangles[2 * k + 1] = [b, d, a];
    }
    out
}

#[test]
fn every_built_in_part_is_the_same_part_from_its_exported_mesh() {
    let config = CellConfig::default();
    // The geometry must match exactly. The physics filter does not take part: a mesh
    // file's physics body is a convex decomposition, not the built-in exact box compound,
    // so its drifts differ by the decomposition's error.
    let settings = PartSettings {
        robust: None,
        ..PartSettings::from_config(&config)
    };
    let gripper = GripperModel::new(GripperConfig::default());
    let dir = std::env::temp_dir().join(format!("cell-planner-roundtrip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in catalogue::NAMES {
        let built_in = PartPlan::compute(name, &settings, &gripper).unwrap();
        let mesh = ObjectModel::load(name, 1.0).unwrap().mesh;
        let exported = dir.join(format!("{name}.stl"));
        mesh_file::write_stl(&mesh, &exported).unwrap();
        let retriangulated = dir.join(format!("{name}-other-diagonals.stl"));
        mesh_file::write_stl(&other_diagonals(&mesh), &retriangulated).unwrap();
        for file in [&exported, &retriangulated] {
            let path = file.to_str().unwrap();
            let from_file = PartPlan::compute(path, &settings, &gripper).unwrap();
            assert_same_part(&built_in, &from_file, path);
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}
