//! Whether a placement stays put: set the part in a world without an arm, step, and
//! measure how far it moved.

use nalgebra::Isometry3;

use crate::part::PartShape;
use crate::world::{Scene, World, WorldSettings};

/// How long a placement is watched (s).
pub const CHECK_DURATION_S: f64 = 3.0;

/// A placement that moves less than this is stable (mm, degrees).
pub const STABLE_MM: f64 = 1.0;
pub const STABLE_DEG: f64 = 1.0;

/// How far a part set at a placement moved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drift {
    /// Largest displacement of the centre of mass over the watch (mm).
    pub drift_mm: f64,
    /// Largest rotation from the placed orientation over the watch (degrees).
    pub drift_deg: f64,
    /// Both below [`STABLE_MM`] and [`STABLE_DEG`].
    pub stable: bool,
}

/// Sets `shape` at `at` in `scene` under `settings` and steps `duration_s`; the drift is
/// the largest over the watch, so a part that rocks back still counts its rocking.
pub fn placement_drift(
    scene: &Scene,
    settings: WorldSettings,
    shape: &PartShape,
    at: &Isometry3<f64>,
    duration_s: f64,
) -> Drift {
    let mut world = World::new(scene, settings);
    world.place_part(shape, at);
    let com_local = world.part_local_centre().unwrap_or_default();
    let start_com = at * nalgebra::Point3::from(com_local);
    let steps = (duration_s / settings.dt_s).ceil() as usize;
    let (mut mm, mut deg) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        world.step();
        let Some(now) = world.part_pose() else {
            break;
        };
        let com = now * nalgebra::Point3::from(com_local);
        mm = mm.max((com - start_com).norm() * 1e3);
        deg = deg.max(at.rotation.angle_to(&now.rotation).to_degrees());
    }
    Drift {
        drift_mm: mm,
        drift_deg: deg,
        stable: mm < STABLE_MM && deg < STABLE_DEG,
    }
}
