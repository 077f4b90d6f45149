//! The arm's inverse kinematics away from its singularities, in the crate's own arithmetic.
//!
//! `rs-opw-kinematics` answers every pose, singular ones included: it recovers free joints
//! at the shoulder and wrist poles, bounds each square root's and arc cosine's round-off,
//! and checks every solution by forward kinematics twice. Away from those poses all of
//! that leaves the closed-form solutions as they are, and the planner asks about such
//! poses nearly always (a moment's straight-line check asks for twenty in a row).
//!
//! [`solutions`] computes the eight closed-form solutions with the crate's operations in
//! the crate's order, so its answers are the crate's to the bit, and declines (`None`)
//! wherever the crate's extra treatment could change one: the wrist centre within 1 mm of
//! the J1 axis or within 1 cm of the shoulder, an elbow triangle within round-off reach of
//! straight or folded, a wrist bend under 1e-4 rad. A test compares the two on random and
//! edge poses.

use std::f64::consts::PI;

use rs_opw_kinematics::glam::{DMat3, DVec3};
use rs_opw_kinematics::kinematic_traits::Pose;
use rs_opw_kinematics::parameters::opw_kinematics::Parameters;

use super::Joints;

/// The wrist centre at least this far from the J1 axis (m): nearer, J1 may be free.
const RADIAL_MIN_M: f64 = 1e-3;
/// Each elbow triangle's shoulder side at least this long, squared (m²).
const SHOULDER_SIDE_MIN_M2: f64 = 1e-4;
/// An arc cosine's argument at least this far inside or outside [-1, 1] (scaled by its
/// denominator): the crate clamps only within its round-off bound, far below this.
const ACOS_MARGIN: f64 = 1e-7;
/// Both estimates of the wrist bend's sine above this: the crate's pole recovery (at
/// 1e-6) does not apply.
const WRIST_BEND_MIN: f64 = 1e-4;

/// Whether the shortcut may be used for `p`: the crate's J2-free (folded elbow) family
/// cannot occur, and the wrist is a spherical one (`b` = 0 keeps J1 free only at the axis).
pub(super) fn applies_to(p: &Parameters) -> bool {
    let kappa = (p.a2 * p.a2 + p.c3 * p.c3).sqrt();
    p.dof == 6 && (p.c2 - kappa).abs() > 1e-6 && p.b == 0.0
}

/// The crate's arc cosine of `numerator / denominator` where it does not clamp; `None`
/// within the margin, where it might.
fn acos(numerator: f64, denominator: f64) -> Option<f64> {
    let excess = numerator.abs() - denominator.abs();
    if excess.abs() <= ACOS_MARGIN * denominator.abs().max(1.0) {
        return None;
    }
    Some(if excess > 0.0 {
        f64::NAN
    } else {
        (numerator / denominator).acos()
    })
}

/// The closed-form solutions of `pose` (robot base frame), each angle in [-π, π], in the
/// crate's order (four arm branches, each with its wrist and the flipped wrist), those out
/// of reach left out; `None` near a singularity or reach limit.
pub(super) fn solutions(p: &Parameters, pose: &Pose) -> Option<([Joints; 8], usize)> {
    // The wrist centre and the arm's two triangles (the crate's `arm_branches`).
    let t = pose.translation;
    let c = t - p.c4 * (pose.rotation * DVec3::Z);
    let radial_squared = c.x * c.x + c.y * c.y - p.b * p.b;
    if radial_squared.is_nan() || radial_squared < RADIAL_MIN_M * RADIAL_MIN_M {
        return None;
    }
    let radial = radial_squared.sqrt();
    let nx1 = radial - p.a1;
    let tmp1 = c.y.atan2(c.x);
    let tmp2 = p.b.atan2(radial);
    let theta1_i = tmp1 - tmp2;
    let theta1_ii = tmp1 + tmp2 - PI;
    let tmp3 = c.z - p.c1;
    let s1_2 = nx1 * nx1 + tmp3 * tmp3;
    let tmp4 = radial + p.a1;
    let s2_2 = tmp4 * tmp4 + tmp3 * tmp3;
    if s1_2 < SHOULDER_SIDE_MIN_M2 || s2_2 < SHOULDER_SIDE_MIN_M2 {
        return None;
    }
    let kappa_2 = p.a2 * p.a2 + p.c3 * p.c3;
    let c2_2 = p.c2 * p.c2;
    let tmp5 = s1_2 + c2_2 - kappa_2;
    let (s1, s2) = (s1_2.sqrt(), s2_2.sqrt());
    let tmp13 = acos(tmp5, 2.0 * s1 * p.c2)?;
    let tmp14 = f64::atan2(nx1, tmp3);
    let tmp6 = s2_2 + c2_2 - kappa_2;
    let tmp15 = acos(tmp6, 2.0 * s2 * p.c2)?;
    let tmp16 = f64::atan2(tmp4, tmp3);
    let tmp7 = s1_2 - c2_2 - kappa_2;
    let tmp8 = s2_2 - c2_2 - kappa_2;
    let tmp9 = 2.0 * p.c2 * f64::sqrt(kappa_2);
    let tmp10 = f64::atan2(p.a2, p.c3);
    let tmp11 = acos(tmp7, tmp9)?;
    let tmp12 = acos(tmp8, tmp9)?;
    let arms = [
        (theta1_i, -tmp13 + tmp14, tmp11 - tmp10),
        (theta1_i, tmp13 + tmp14, -tmp11 - tmp10),
        (theta1_ii, -tmp15 - tmp16, tmp12 - tmp10),
        (theta1_ii, tmp15 - tmp16, -tmp12 - tmp10),
    ];

    // The wrist of each arm branch (the crate's `wrist_branch`, regular case).
    let m3 = DMat3::from_quat(pose.rotation);
    let r = |row: usize, col: usize| m3.col(col)[row];
    let mut out = [[0.0; 6]; 8];
    let mut count = 0;
    for (q1, q2, q3) in arms {
        if !(q2.is_finite() && q3.is_finite()) {
            // Out of reach on this branch: the crate's candidates are not finite.
            continue;
        }
        let (sin1, cos1) = q1.sin_cos();
        let (sin23, cos23) = (q2 + q3).sin_cos();
        let m = r(0, 2) * sin23 * cos1 + r(1, 2) * sin23 * sin1 + r(2, 2) * cos23;
        let q4_y = r(1, 2) * cos1 - r(0, 2) * sin1;
        let q4_x = r(0, 2) * cos23 * cos1 + r(1, 2) * cos23 * sin1 - r(2, 2) * sin23;
        let q6_y = r(0, 1) * sin23 * cos1 + r(1, 1) * sin23 * sin1 + r(2, 1) * cos23;
        let q6_x = -r(0, 0) * sin23 * cos1 - r(1, 0) * sin23 * sin1 - r(2, 0) * cos23;
        let sin5_e1 = q4_x.hypot(q4_y);
        let sin5_e2 = q6_x.hypot(q6_y);
        if !(sin5_e1 > WRIST_BEND_MIN && sin5_e2 > WRIST_BEND_MIN) {
            return None;
        }
        let q5 = sin5_e1.atan2(m.clamp(-1.0, 1.0));
        let (q4, q6) = (q4_y.atan2(q4_x), q6_y.atan2(q6_x));
        for (w4, w5, w6) in [(q4, q5, q6), (q4 + PI, -q5, q6 - PI)] {
            let theta = [q1, q2, q3, w4, w5, w6];
            let mut joints: Joints =
                std::array::from_fn(|i| (theta[i] + p.offsets[i]) * p.sign_corrections[i] as f64);
            // The crate's `inverse_intern`: every angle into [-π, π].
            for angle in &mut joints {
                if !angle.is_finite() {
                    return None;
                }
                while *angle > PI {
                    *angle -= 2.0 * PI;
                }
                while *angle < -PI {
                    *angle += 2.0 * PI;
                }
            }
            out[count] = joints;
            count += 1;
        }
    }
    Some((out, count))
}

/// The crate's `normalize_near`: `now` moved by whole turns to within half a turn of
/// `near`.
pub(super) fn normalize_near(now: f64, near: f64) -> f64 {
    let diff = (now - near + PI).rem_euclid(2.0 * PI) - PI;
    near + diff
}
