//! Forward kinematics from the URDF chain.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use crate::model::{JOINT_COUNT, RobotModel, Step};

/// The pose of every link in the robot base frame, indexed like [`RobotModel::links`].
#[derive(Debug, Clone, PartialEq)]
pub struct LinkPoses(pub Vec<Isometry3<f64>>);

impl LinkPoses {
    /// Pose of link `index`.
    pub fn get(&self, index: usize) -> &Isometry3<f64> {
        &self.0[index]
    }
}

impl Step {
    /// Child frame in the parent frame for joint values `q`.
    fn transform(&self, q: &[f64; JOINT_COUNT]) -> Isometry3<f64> {
        match self.revolute {
            Some((joint, axis)) => self.origin * UnitQuaternion::from_axis_angle(&axis, q[joint]),
            None => self.origin,
        }
    }
}

impl RobotModel {
    /// Every link frame in the robot base frame.
    pub fn forward(&self, q: &[f64; JOINT_COUNT]) -> LinkPoses {
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        for step in &self.steps {
            poses[step.child] = poses[step.parent] * step.transform(q);
        }
        LinkPoses(poses)
    }

    /// Each joint's axis (a point on it and its unit direction) in the frame `links` are
    /// given in: a joint turns its child link about the axis through the child's origin.
    pub fn joint_axes(&self, links: &LinkPoses) -> [(Point3<f64>, Vector3<f64>); JOINT_COUNT] {
        let mut axes = [(Point3::origin(), Vector3::z()); JOINT_COUNT];
        for step in &self.steps {
            if let Some((joint, axis)) = step.revolute {
                let child = links.get(step.child);
                axes[joint] = (
                    Point3::from(child.translation.vector),
                    child.rotation * axis.into_inner(),
                );
            }
        }
        axes
    }

    /// The flange (`tool0`) frame in the robot base frame.
    pub fn flange(&self, q: &[f64; JOINT_COUNT]) -> Isometry3<f64> {
        self.flange_chain
            .iter()
            .fold(Isometry3::identity(), |pose, &s| {
                pose * self.steps[s].transform(q)
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn flange_at_zero_is_where_the_datasheet_puts_it() {
        let robot = RobotModel::builtin().unwrap();
        let flange = robot.flange(&[0.0; 6]);
        let expected = Vector3::new(0.515, 0.0, 0.712);
        assert!(
            (flange.translation.vector - expected).norm() < 1e-12,
            "{flange}"
        );
        // Tool z points forward (+x) at the zero pose.
        let z = flange.rotation * Vector3::z();
        assert!((z - Vector3::x()).norm() < 1e-12, "{z}");
    }

    #[test]
    fn flange_only_path_matches_full_tree() {
        let robot = RobotModel::builtin().unwrap();
        let q = [0.3, -0.4, 0.5, 1.2, -0.7, 2.5];
        let full = robot.forward(&q);
        let flange = robot.flange(&q);
        let diff = full.get(robot.flange_link()).inverse() * flange;
        assert!(diff.translation.vector.norm() < 1e-12);
        assert!(diff.rotation.angle() < 1e-12);
    }

    #[test]
    fn joint_one_turns_the_arm_about_the_vertical() {
        let robot = RobotModel::builtin().unwrap();
        let flange = robot.flange(&[std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let expected = Vector3::new(0.0, 0.515, 0.712);
        assert!(
            (flange.translation.vector - expected).norm() < 1e-12,
            "{flange}"
        );
    }
}
