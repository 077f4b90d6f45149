//! The random requests of the trials: a generator seeded per trial, the same on every
//! platform, so a seed's trials repeat in any order, on any thread and in any shard.

use super::spec::GridPoint;
use crate::graph::PartPlan;
use crate::plan::TablePose;

/// The start and goal of trial `index` at `point`: placements uniform over the part's planar
/// placements, yaws uniform in [0, 2π).
pub fn draw(
    seed: u64,
    object: &str,
    point: &GridPoint,
    index: usize,
    part: &PartPlan,
) -> (TablePose, TablePose) {
    let mut rng = SplitMix64::new(
        [
            fnv1a(object.as_bytes()),
            point.ix as u64,
            point.iy as u64,
            index as u64,
        ]
        .into_iter()
        .fold(seed, |h, v| SplitMix64::new(h ^ v).next()),
    );
    let n = part.planar.len();
    let mut pose = || TablePose {
        x_m: point.x_m,
        y_m: point.y_m,
        placement: ((rng.unit() * n as f64) as usize).min(n - 1),
        yaw_rad: rng.unit() * std::f64::consts::TAU,
    };
    let start = pose();
    (start, pose())
}

/// FNV-1a: a stable hash of the object's name for the trial seeds.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Steele, Lea and Flood's SplitMix64: small, fast and the same on every platform and
/// crate version, which keeps a seed's trials reproducible.
struct SplitMix64(u64);

impl SplitMix64 {
    fn new(seed: u64) -> Self {
        Self(seed)
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}
