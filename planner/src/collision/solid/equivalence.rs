//! The fast queries against the exhaustive ones they stand for, on random poses: a
//! built-in part's box union against its triangles, and a mesh file's triangle tree
//! against every triangle in turn. Same verdicts, and distances that are lower bounds.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::gaps::ray_triangle;
use super::{Convex, SolidMesh};
use crate::geometry::TriMesh;
use crate::object::{ObjectModel, catalogue, mesh_file};

const POSES: usize = 10_000;
/// Distances are capped here, as the motion checks cap them.
const CAP_M: f64 = 0.25;

fn random_rotation(rng: &mut StdRng) -> UnitQuaternion<f64> {
    loop {
        let q = nalgebra::Quaternion::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if q.norm() > 0.1 {
            return UnitQuaternion::from_quaternion(q);
        }
    }
}

/// A random box or ball about the solid: centre within its bounds widened by 30 mm,
/// sizes 1–40 mm.
fn random_primitive(rng: &mut StdRng, solid: &SolidMesh, ball: bool) -> Convex {
    let (lo, hi) = solid.bounds_at(&Isometry3::identity());
    let center = Point3::from(Vector3::from_fn(|i, _| {
        rng.random_range(lo[i] - 0.03..hi[i] + 0.03)
    }));
    if ball {
        return Convex::Ball {
            center,
            radius: rng.random_range(0.001..0.04),
        };
    }
    Convex::Cuboid {
        pose: Isometry3::from_parts(Translation3::from(center.coords), random_rotation(rng)),
        half: Vector3::from_fn(|_, _| rng.random_range(0.001..0.04)),
    }
}

/// Every triangle in turn, no tree and no boxes: whether the primitive meets the solid.
fn intersects_exhaustive(solid: &SolidMesh, primitive: &Convex) -> bool {
    solid
        .triangles
        .iter()
        .any(|t| primitive.gap_to(&solid.corners(t), f64::MIN_POSITIVE) <= 0.0)
        || solid.wholly_inside_one_another(primitive, &primitive.bounds())
}

/// Every triangle in turn: the smallest of their lower bounds, capped, 0 when inside.
fn distance_exhaustive(solid: &SolidMesh, primitive: &Convex) -> f64 {
    let nearest = solid
        .triangles
        .iter()
        .map(|t| primitive.gap_to(&solid.corners(t), f64::INFINITY))
        .fold(CAP_M, f64::min);
    if nearest > 0.0 && solid.wholly_inside_one_another(primitive, &primitive.bounds()) {
        return 0.0;
    }
    nearest
}

/// The true distance from a box to the union, within f32 (parry's, box by box).
fn parry_distance(solid: &SolidMesh, primitive: &Convex) -> f64 {
    let Convex::Cuboid { pose, half } = primitive else {
        unreachable!("boxes only");
    };
    let shape = parry3d::shape::Cuboid::new(crate::collision::vec3(half));
    let boxes = solid.boxes.as_ref().expect("a box union");
    boxes
        .iter()
        .map(|b| {
            let center = nalgebra::center(&b.lo, &b.hi);
            let other = parry3d::shape::Cuboid::new(crate::collision::vec3(&((b.hi - b.lo) / 2.0)));
            parry3d::query::distance(
                &crate::collision::pose(pose),
                &shape,
                &crate::collision::pose(&Isometry3::translation(center.x, center.y, center.z)),
                &other,
            )
            .map_or(0.0, |d| f64::from(d.distance))
        })
        .fold(f64::INFINITY, f64::min)
}

#[derive(Default)]
struct Tally {
    meeting: usize,
    apart: usize,
}

impl Tally {
    fn count(&mut self, meets: bool) {
        if meets {
            self.meeting += 1;
        } else {
            self.apart += 1;
        }
    }

    /// Both verdicts came up often enough for the comparison to test both.
    fn assert_both(&self, what: &str) {
        assert!(
            self.meeting > POSES / 10 && self.apart > POSES / 10,
            "{what}: {} meeting, {} apart: not a test of both verdicts",
            self.meeting,
            self.apart
        );
    }
}

#[test]
fn a_built_in_part_answers_from_its_boxes_as_from_its_triangles() {
    let mut rng = StdRng::seed_from_u64(12);
    for name in catalogue::NAMES {
        let object = ObjectModel::load(name, 1.0).expect("built-in part");
        let solid = &object.solid.mesh;
        assert!(
            solid.boxes.is_some(),
            "{name} is answered from its triangles"
        );
        let mut tally = Tally::default();
        for k in 0..POSES {
            let primitive = random_primitive(&mut rng, solid, k % 4 == 3);
            let (fast, slow) = (
                solid.intersects(&primitive),
                solid.intersects_triangles(&primitive),
            );
            assert_eq!(fast, slow, "{name}: meets {primitive:?}");
            assert_eq!(
                slow,
                intersects_exhaustive(solid, &primitive),
                "{name}: tree"
            );
            let (near, far) = (
                solid.distance(&primitive, CAP_M),
                solid.distance_triangles(&primitive, CAP_M),
            );
            assert_eq!(
                near == 0.0,
                fast,
                "{name}: distance {near} for {primitive:?}"
            );
            assert_eq!(far == 0.0, fast, "{name}: triangles' distance {far}");
            match primitive {
                // Exact both ways.
                Convex::Ball { .. } => {
                    assert!((near - far).abs() < 1e-12, "{name}: ball {near} vs {far}")
                }
                // Lower bounds of the true distance (parry's within f32).
                Convex::Cuboid { .. } => {
                    let truth = parry_distance(solid, &primitive).min(CAP_M);
                    assert!(near <= truth + 1e-5, "{name}: {near} > {truth}");
                    assert!(far <= truth + 1e-5, "{name}: triangles {far} > {truth}");
                }
                Convex::Cylinder { .. } => unreachable!(),
            }
            tally.count(fast);
        }
        tally.assert_both(name);
    }
}

/// Each triangle split in four at its edges' midpoints.
fn subdivided(mesh: &TriMesh) -> TriMesh {
    let mut out = TriMesh {
        vertices: mesh.vertices.clone(),
        triangles: Vec::new(),
    };
    let mut midpoints = std::collections::HashMap::new();
    let mut mid = |out: &mut TriMesh, a: u32, b: u32| -> u32 {
        *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let p = nalgebra::center(&out.vertices[a as usize], &out.vertices[b as usize]);
            out.vertices.push(p);
            (out.vertices.len() - 1) as u32
        })
    };
    for &[a, b, c] in &mesh.triangles {
        let (ab, bc, ca) = (
            mid(&mut out, a, b),
            mid(&mut out, b, c),
            mid(&mut out, c, a),
        );
        out.triangles
            .extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    out
}

#[test]
fn a_mesh_files_tree_answers_as_every_triangle_in_turn() {
    // The lid, its triangles split twice (a deep tree), through a real STL file.
    let lid = catalogue::boxes("1t1p").expect("lid").boundary_mesh();
    let fine = subdivided(&subdivided(&lid));
    let dir = std::env::temp_dir().join(format!("solid-equivalence-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("lid-fine.stl");
    mesh_file::write_stl(&fine, &file).unwrap();
    let object = ObjectModel::load(file.to_str().unwrap(), 1.0).expect("mesh file");
    std::fs::remove_dir_all(&dir).ok();
    let solid = &object.solid.mesh;
    assert!(solid.boxes.is_none() && solid.triangles.len() >= 16 * lid.triangles.len());
    let mut rng = StdRng::seed_from_u64(13);
    let mut tally = Tally::default();
    for k in 0..POSES {
        let primitive = random_primitive(&mut rng, solid, k % 4 == 3);
        let meets = solid.intersects(&primitive);
        assert_eq!(
            meets,
            intersects_exhaustive(solid, &primitive),
            "{primitive:?}"
        );
        let (tree, every) = (
            solid.distance(&primitive, CAP_M),
            distance_exhaustive(solid, &primitive),
        );
        assert_eq!(tree == 0.0, meets, "distance {tree} for {primitive:?}");
        assert_eq!(every == 0.0, meets, "every triangle's distance {every}");
        // The tree's bound is never looser: it also has the boxes' gaps.
        assert!(tree >= every - 1e-15, "{tree} < {every}");
        if let Convex::Ball { .. } = primitive {
            assert!((tree - every).abs() < 1e-12, "ball {tree} vs {every}");
        }
        // A ray from the centre: the same first crossing.
        let dir = random_rotation(&mut rng) * Vector3::x();
        let origin = primitive.center();
        let every_ray = solid
            .triangles
            .iter()
            .filter_map(|t| ray_triangle(&origin, &dir, &solid.corners(t)))
            .filter(|s| (0.0..=0.3).contains(s))
            .fold(None, |best: Option<f64>, s| {
                Some(best.map_or(s, |b| b.min(s)))
            });
        assert_eq!(solid.cast_ray(&origin, &dir, 0.3), every_ray);
        tally.count(meets);
    }
    tally.assert_both("the lid from a file");
}
