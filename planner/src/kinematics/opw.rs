//! Analytic IK through `rs-opw-kinematics`, with joint limits from the URDF.

use std::f64::consts::{PI, TAU};

use cell_robot::{JOINT_COUNT, RobotModel};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use rs_opw_kinematics::glam::{DQuat, DVec3};
use rs_opw_kinematics::kinematic_traits::{Kinematics, Pose};
use rs_opw_kinematics::kinematics_impl::OPWKinematics;
use rs_opw_kinematics::parameters::opw_kinematics::Parameters;

/// Joint values, radians, J1 first.
pub type Joints = [f64; JOINT_COUNT];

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
    lower: Joints,
    upper: Joints,
}

impl ArmKinematics {
    /// The IRB140's analytic model with the limits of `robot` (its URDF).
    pub fn irb140(robot: &RobotModel) -> Self {
        Self {
            opw: OPWKinematics::new(irb140_parameters()),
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
            self.for_each_turn(&base, |q| {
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
        // inverse_continuing already picks turns near the seed and resolves wrist
        // singularities towards it; limits decide among what is left.
        let mut best: Option<(f64, Joints)> = None;
        for base in self.opw.inverse_continuing(&pose, seed) {
            self.for_each_turn(&base, |q| {
                let cost = joint_distance(q, seed);
                if best.is_none_or(|(c, _)| cost < c) {
                    best = Some((cost, *q));
                }
            });
        }
        best.map(|(_, q)| q)
    }

    /// Whether `q` is within the limits.
    pub fn within_limits(&self, q: &Joints) -> bool {
        q.iter()
            .enumerate()
            .all(|(i, v)| v.is_finite() && *v >= self.lower[i] && *v <= self.upper[i])
    }

    /// Calls `f` with every variant of `q` shifted by whole turns per joint that stays
    /// within the limits.
    fn for_each_turn(&self, q: &Joints, mut f: impl FnMut(&Joints)) {
        let options: [Vec<f64>; JOINT_COUNT] = std::array::from_fn(|i| {
            let v = q[i];
            (-2..=2)
                .map(|k| v + k as f64 * TAU)
                .filter(|w| *w >= self.lower[i] - 1e-12 && *w <= self.upper[i] + 1e-12)
                .map(|w| w.clamp(self.lower[i], self.upper[i]))
                .collect()
        });
        let mut index = [0usize; JOINT_COUNT];
        if options.iter().any(Vec::is_empty) {
            return;
        }
        loop {
            let candidate: Joints = std::array::from_fn(|i| options[i][index[i]]);
            f(&candidate);
            // Odometer over the per-joint options.
            let mut j = 0;
            loop {
                index[j] += 1;
                if index[j] < options[j].len() {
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
