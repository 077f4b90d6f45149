//! Analytic IK through `rs-opw-kinematics`, with joint limits from the URDF.

use std::f64::consts::{PI, TAU};

use cell_robot::{JOINT_COUNT, RobotModel};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use rs_opw_kinematics::glam::{DQuat, DVec3};
use rs_opw_kinematics::kinematic_traits::{Kinematics, Pose};
use rs_opw_kinematics::kinematics_impl::OPWKinematics;
use rs_opw_kinematics::parameters::opw_kinematics::Parameters;

use super::{Joints, regular};

/// IRB140 OPW parameters (DESIGN §4).
pub fn irb140_parameters() -> Parameters {
    Parameters {
        a1: 0.070,
        a2: 0.0,
        b: 0.0,
        c1: 0.352,
        c2: 0.360,
        c3: 0.380,
        c4: 0.065,
        offsets: [0.0, 0.0, -PI / 2.0, 0.0, 0.0, 0.0],
        sign_corrections: [1; 6],
        dof: 6,
    }
}

/// Analytic kinematics of one arm with its joint limits.
pub struct ArmKinematics {
    opw: OPWKinematics,
    parameters: Parameters,
    /// The closed-form shortcut of [`regular`] is valid for these parameters.
    regular: bool,
    lower: Joints,
    upper: Joints,
}

impl ArmKinematics {
    /// The IRB140's analytic model with the limits of `robot` (its URDF).
    pub fn irb140(robot: &RobotModel) -> Self {
        let parameters = irb140_parameters();
        Self {
            opw: OPWKinematics::new(parameters),
            regular: regular::applies_to(&parameters),
            parameters,
            lower: robot.lower_limits(),
            upper: robot.upper_limits(),
        }
    }

    /// Flange pose of `q` by the analytic model; `None` for non-finite input.
    pub fn forward(&self, q: &Joints) -> Option<Isometry3<f64>> {
        self.opw.try_forward(q).ok().map(|p| to_isometry(&p))
    }

    /// Every solution for `flange` (robot base frame) within the joint limits, each joint
    /// also taken one or two turns away where its range allows (J4, J6).
    pub fn solutions(&self, flange: &Isometry3<f64>) -> Vec<Joints> {
        let Some(pose) = to_pose(flange) else {
            return Vec::new();
        };
        let mut out: Vec<Joints> = Vec::new();
        for base in self.opw.inverse(&pose) {
            let Some(turns) = self.turns(&base) else {
                continue;
            };
            turns.for_each(|q| {
                let duplicate = out
                    .iter()
                    .any(|o| o.iter().zip(q).all(|(a, b)| (a - b).abs() < 1e-9));
                if !duplicate {
                    out.push(*q);
                }
            });
        }
        out
    }

    /// The solution for `flange` closest to `seed` (weighted towards the wrist joints moving
    /// least), or `None` when no solution is within limits.
    pub fn nearest(&self, flange: &Isometry3<f64>, seed: &Joints) -> Option<Joints> {
        let pose = to_pose(flange)?;
        if !seed.iter().all(|v| v.is_finite()) {
            return None;
        }
        // Away from singularities the closed-form solutions are the crate's, to the bit
        // (see `regular`); what the crate's `inverse_continuing` does with them follows.
        if let Some((mut found, count)) = self
            .regular
            .then(|| regular::solutions(&self.parameters, &pose))
            .flatten()
        {
            let found = &mut found[..count];
            for q in found.iter_mut() {
                for (v, near) in q.iter_mut().zip(seed) {
                    *v = regular::normalize_near(*v, *near);
                }
            }
            found.sort_by(|a, b| {
                joint_distance(a, seed)
                    .partial_cmp(&joint_distance(b, seed))
                    .unwrap_or(std::cmp::Ordering::Equal)
            });
            return self.nearest_among(found, seed);
        }
        // inverse_continuing already picks turns near the seed and resolves wrist
        // singularities towards it; limits decide among what is left.
        self.nearest_among(&self.opw.inverse_continuing(&pose, seed), seed)
    }

    /// [`Self::nearest`] by the crate alone and every turn combination tried, and whether
    /// the shortcut would have answered: what the equivalence test compares against.
    #[cfg(test)]
    pub(super) fn nearest_by_crate(
        &self,
        flange: &Isometry3<f64>,
        seed: &Joints,
    ) -> (Option<Joints>, bool) {
        let Some(pose) = to_pose(flange) else {
            return (None, false);
        };
        if !seed.iter().all(|v| v.is_finite()) {
            return (None, false);
        }
        let shortcut = regular::solutions(&self.parameters, &pose).is_some();
        // Every turn combination of every solution, the first closest kept.
        let mut best: Option<(f64, Joints)> = None;
        for base in self.opw.inverse_continuing(&pose, seed) {
            let Some(turns) = self.turns(&base) else {
                continue;
            };
            turns.for_each(|q| {
                let cost = joint_distance(q, seed);
                if best.is_none_or(|(c, _)| cost < c) {
                    best = Some((cost, *q));
                }
            });
        }
        (best.map(|(_, q)| q), shortcut)
    }

    /// Of `bases` and their variants by whole turns within the limits, the first closest
    /// to `seed`.
    fn nearest_among(&self, bases: &[Joints], seed: &Joints) -> Option<Joints> {
        let mut best: Option<(f64, Joints)> = None;
        let mut offer = |q: &Joints| {
            let cost = joint_distance(q, seed);
            if best.is_none_or(|(c, _)| cost < c) {
                best = Some((cost, *q));
            }
        };
        for base in bases {
            let Some(turns) = self.turns(base) else {
                continue;
            };
            match turns.clear_nearest(seed) {
                Some(q) => offer(&q),
                None => turns.for_each(&mut offer),
            }
        }
        best.map(|(_, q)| q)
    }

    /// Whether `q` is within the limits.
    pub fn within_limits(&self, q: &Joints) -> bool {
        q.iter()
            .enumerate()
            .all(|(i, v)| v.is_finite() && *v >= self.lower[i] && *v <= self.upper[i])
    }

    /// The variants of `q` shifted by whole turns per joint that stay within the limits;
    /// `None` when a joint has none.
    fn turns(&self, q: &Joints) -> Option<Turns> {
        let mut turns = Turns {
            options: [[0.0; 5]; JOINT_COUNT],
            counts: [0; JOINT_COUNT],
        };
        for (i, v) in q.iter().enumerate() {
            let (lower, upper) = (self.lower[i], self.upper[i]);
            for k in -2..=2 {
                let w = v + k as f64 * TAU;
                if w >= lower - 1e-12 && w <= upper + 1e-12 {
                    turns.options[i][turns.counts[i]] = w.clamp(lower, upper);
                    turns.counts[i] += 1;
                }
            }
            if turns.counts[i] == 0 {
                return None;
            }
        }
        Some(turns)
    }
}

/// Per joint, the values a whole number of turns (-2 ..= 2) from a solution within the
/// limits: every combination is a solution of the same pose.
struct Turns {
    options: [[f64; 5]; JOINT_COUNT],
    counts: [usize; JOINT_COUNT],
}

impl Turns {
    /// Calls `f` with every combination, the first joint's options turning fastest.
    fn for_each(&self, mut f: impl FnMut(&Joints)) {
        let mut index = [0usize; JOINT_COUNT];
        loop {
            let candidate: Joints = std::array::from_fn(|i| self.options[i][index[i]]);
            f(&candidate);
            // Odometer over the per-joint options.
            let mut j = 0;
            loop {
                index[j] += 1;
                if index[j] < self.counts[j] {
                    break;
                }
                index[j] = 0;
                j += 1;
                if j == JOINT_COUNT {
                    return;
                }
            }
        }
    }

    /// The combination closest to `seed`, found joint by joint: when each joint's
    /// nearest option is nearer than its others by a clear margin, that combination's
    /// distance is below every other's (sums of larger terms are larger, far beyond
    /// rounding), so it is what [`Self::for_each`] would find first. `None` when some
    /// joint's options tie or nearly tie: only the enumeration decides then.
    fn clear_nearest(&self, seed: &Joints) -> Option<Joints> {
        const MARGIN_RAD: f64 = 1e-9;
        let mut q = [0.0; JOINT_COUNT];
        for i in 0..JOINT_COUNT {
            let options = &self.options[i][..self.counts[i]];
            let (mut best, mut best_d, mut second_d) = (options[0], f64::INFINITY, f64::INFINITY);
            for &w in options {
                let d = (w - seed[i]).abs();
                if d < best_d {
                    (best, best_d, second_d) = (w, d, best_d);
                } else if d < second_d {
                    second_d = d;
                }
            }
            if second_d - best_d <= MARGIN_RAD {
                return None;
            }
            q[i] = best;
        }
        Some(q)
    }
}

/// Sum of absolute joint differences: every joint's travel counts the same.
fn joint_distance(a: &Joints, b: &Joints) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum()
}

fn to_pose(iso: &Isometry3<f64>) -> Option<Pose> {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Pose::try_from_parts(
        DVec3::new(t.x, t.y, t.z),
        DQuat::from_xyzw(q.i, q.j, q.k, q.w),
    )
    .ok()
}

fn to_isometry(pose: &Pose) -> Isometry3<f64> {
    let t = pose.translation;
    let r = pose.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x, t.y, t.z),
        UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}
