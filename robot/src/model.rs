//! Loading a serial 6-axis manipulator from URDF into a compact model.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use cell_config::{Cell, CellSource};

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

/// Number of actuated joints of the arm.
pub const JOINT_COUNT: usize = 6;

/// The embedded IRB140 URDF (`robot/irb140.urdf`).
pub const IRB140_URDF: &str = include_str!("../irb140.urdf");

/// Name of the flange link the gripper mounts to.
pub const FLANGE_LINK: &str = "tool0";

/// What can be wrong with a robot description.
#[derive(Debug, thiserror::Error)]
pub enum RobotModelError {
    #[error(
        "cannot parse URDF `{source_name}`: {message}\n  fix: check the XML against the URDF specification"
    )]
    Parse {
        source_name: String,
        message: String,
    },
    #[error("URDF `{source_name}`: {message}")]
    Structure {
        source_name: String,
        message: String,
    },
}

/// A collision/visual primitive in its link's frame. Cylinders have their axis along local z
/// (the URDF convention).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Primitive {
    Cuboid { half_extents_m: Vector3<f64> },
    Cylinder { radius_m: f64, half_length_m: f64 },
    Sphere { radius_m: f64 },
}

/// A primitive placed in a link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    pub origin: Isometry3<f64>,
    pub primitive: Primitive,
}

/// One link with its collision shapes.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkModel {
    pub name: String,
    pub shapes: Vec<Shape>,
}

/// One actuated revolute joint with its limits.
#[derive(Debug, Clone, PartialEq)]
pub struct JointModel {
    pub name: String,
    pub lower_rad: f64,
    pub upper_rad: f64,
    pub velocity_limit_rad_s: f64,
}

/// How one link's frame follows from its parent's.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Step {
    pub parent: usize,
    pub child: usize,
    pub origin: Isometry3<f64>,
    /// Joint index and axis for revolute joints, `None` for fixed ones.
    pub revolute: Option<(usize, Unit<Vector3<f64>>)>,
}

/// A serial manipulator: links in tree order from the base, six revolute joints.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    pub name: String,
    pub links: Vec<LinkModel>,
    pub joints: [JointModel; JOINT_COUNT],
    pub(crate) steps: Vec<Step>,
    /// Steps from the base to the flange only, for the fast flange-only path.
    pub(crate) flange_chain: Vec<usize>,
    pub(crate) flange_link: usize,
}

impl RobotModel {
    /// The embedded IRB140.
    pub fn builtin() -> Result<Self, RobotModelError> {
        Self::from_urdf_str(IRB140_URDF, "builtin irb140.urdf")
    }

    /// The model a cell file names in `robot.urdf`: "builtin", or a path relative to the
    /// cell file's folder.
    pub fn for_cell(cell: &Cell) -> Result<Self, RobotModelError> {
        let urdf = &cell.config.robot.urdf;
        if urdf == "builtin" {
            return Self::builtin();
        }
        let base = match &cell.source {
            CellSource::File(file) => file.parent().map(Path::to_path_buf).unwrap_or_default(),
            CellSource::Embedded => PathBuf::new(),
        };
        let path = base.join(urdf);
        let text = std::fs::read_to_string(&path).map_err(|e| RobotModelError::Structure {
            source_name: path.display().to_string(),
            message: format!("cannot read it: {e}\n  fix: set robot.urdf to \"builtin\" or to an existing file (relative to the cell file)"),
        })?;
        Self::from_urdf_str(&text, &path.display().to_string())
    }

    /// Parses a URDF text; `source_name` names it in errors (a path or "builtin").
    pub fn from_urdf_str(text: &str, source_name: &str) -> Result<Self, RobotModelError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| RobotModelError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
        let fail = |message: String| RobotModelError::Structure {
            source_name: source_name.to_string(),
            message,
        };
        let links = read_links(&robot).map_err(fail)?;
        let tree = JointTree::new(&robot, &links).map_err(fail)?;
        let flange_link = links
            .iter()
            .position(|l| l.name == FLANGE_LINK)
            .ok_or_else(|| {
                fail(format!(
                    "no link named `{FLANGE_LINK}`\n  fix: name the flange frame `{FLANGE_LINK}`"
                ))
            })?;
        let path = tree.path_to(flange_link);
        let (joints, joint_of_edge) = arm_joints(&robot, &tree, &path, &links).map_err(fail)?;
        let (steps, step_of_edge) = tree_steps(&robot, &tree, &joint_of_edge).map_err(fail)?;
        let flange_chain = path.iter().map(|edge| step_of_edge[edge]).collect();
        Ok(Self {
            name: robot.name,
            links,
            joints,
            steps,
            flange_chain,
            flange_link,
        })
    }

    /// Index of the link called `name`.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of the flange link (`tool0`).
    pub fn flange_link(&self) -> usize {
        self.flange_link
    }

    /// Parent link of each link (`None` for the base), for skipping adjacent-link collisions.
    pub fn parent_links(&self) -> Vec<Option<usize>> {
        let mut parents = vec![None; self.links.len()];
        for step in &self.steps {
            parents[step.child] = Some(step.parent);
        }
        parents
    }

    /// Which joints move each link relative to the base: those on its path from the base.
    /// Two links move relative to one another only through the joints one of them has
    /// and the other has not.
    pub fn joints_moving_links(&self) -> Vec<[bool; JOINT_COUNT]> {
        let mut moving = vec![[false; JOINT_COUNT]; self.links.len()];
        // Steps run in tree order: a parent's set is complete before its children's.
        for step in &self.steps {
            let mut set = moving[step.parent];
            if let Some((joint, _)) = step.revolute {
                set[joint] = true;
            }
            moving[step.child] = set;
        }
        moving
    }

    /// Lower joint limits (rad).
    pub fn lower_limits(&self) -> [f64; JOINT_COUNT] {
        std::array::from_fn(|i| self.joints[i].lower_rad)
    }

    /// Upper joint limits (rad).
    pub fn upper_limits(&self) -> [f64; JOINT_COUNT] {
        std::array::from_fn(|i| self.joints[i].upper_rad)
    }

    /// Joint speed limits (rad/s).
    pub fn velocity_limits(&self) -> [f64; JOINT_COUNT] {
        std::array::from_fn(|i| self.joints[i].velocity_limit_rad_s)
    }

    /// An upper bound on how far the flange can be from the base (m): the sum of the
    /// joint offsets along the chain (no pose can stretch the arm further).
    pub fn flange_reach_bound_m(&self) -> f64 {
        self.flange_chain
            .iter()
            .map(|&s| self.steps[s].origin.translation.vector.norm())
            .sum()
    }

    /// True when every joint value is finite and within its limits (inclusive, with `slack`).
    pub fn within_limits(&self, q: &[f64; JOINT_COUNT], slack_rad: f64) -> bool {
        q.iter().zip(&self.joints).all(|(v, j)| {
            v.is_finite() && *v >= j.lower_rad - slack_rad && *v <= j.upper_rad + slack_rad
        })
    }
}

fn read_links(robot: &urdf_rs::Robot) -> Result<Vec<LinkModel>, String> {
    let mut links = Vec::with_capacity(robot.links.len());
    for link in &robot.links {
        let mut shapes = Vec::new();
        for collision in &link.collision {
            let primitive = primitive(&collision.geometry).map_err(|what| {
                format!(
                    "link `{}` has {what} collision geometry\n  fix: use box, cylinder or sphere primitives",
                    link.name
                )
            })?;
            shapes.push(Shape {
                origin: isometry(&collision.origin),
                primitive,
            });
        }
        if links.iter().any(|l: &LinkModel| l.name == link.name) {
            return Err(format!("link `{}` is defined twice", link.name));
        }
        links.push(LinkModel {
            name: link.name.clone(),
            shapes,
        });
    }
    Ok(links)
}

/// Joints as edges between link indices, with one parent per link and one root.
struct JointTree {
    /// (parent link, child link) per URDF joint, in URDF order.
    edges: Vec<(usize, usize)>,
    /// The edge whose child each link is.
    parent_edge: Vec<Option<usize>>,
    root: usize,
}

impl JointTree {
    fn new(robot: &urdf_rs::Robot, links: &[LinkModel]) -> Result<Self, String> {
        let index: HashMap<&str, usize> = links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.as_str(), i))
            .collect();
        let link_of = |name: &str, joint: &str| {
            index.get(name).copied().ok_or_else(|| {
                format!("joint `{joint}` refers to link `{name}`, which is not defined")
            })
        };
        let mut parent_edge = vec![None; links.len()];
        let mut edges = Vec::with_capacity(robot.joints.len());
        for joint in &robot.joints {
            let parent = link_of(&joint.parent.link, &joint.name)?;
            let child = link_of(&joint.child.link, &joint.name)?;
            if parent_edge[child].replace(edges.len()).is_some() {
                return Err(format!("link `{}` has two parent joints", joint.child.link));
            }
            edges.push((parent, child));
        }
        let roots: Vec<usize> = (0..links.len())
            .filter(|&i| parent_edge[i].is_none())
            .collect();
        let [root] = roots[..] else {
            let names: Vec<&str> = roots.iter().map(|&i| links[i].name.as_str()).collect();
            return Err(format!(
                "expected exactly one root link, found {}: {names:?}",
                roots.len()
            ));
        };
        Ok(Self {
            edges,
            parent_edge,
            root,
        })
    }

    /// Edges from the root to `link`, root first.
    fn path_to(&self, mut link: usize) -> Vec<usize> {
        let mut path = Vec::new();
        while let Some(edge) = self.parent_edge[link] {
            path.push(edge);
            link = self.edges[edge].0;
        }
        path.reverse();
        path
    }
}

/// The six revolute joints on the base-to-flange path, and which edge each one is.
fn arm_joints(
    robot: &urdf_rs::Robot,
    tree: &JointTree,
    path: &[usize],
    links: &[LinkModel],
) -> Result<([JointModel; JOINT_COUNT], HashMap<usize, usize>), String> {
    let mut models = Vec::with_capacity(JOINT_COUNT);
    let mut joint_of_edge = HashMap::new();
    for &edge in path {
        let joint = &robot.joints[edge];
        match joint.joint_type {
            urdf_rs::JointType::Fixed => continue,
            urdf_rs::JointType::Revolute => {}
            ref other => {
                return Err(format!(
                    "joint `{}` is {other:?}; the arm must be revolute and fixed joints only",
                    joint.name
                ));
            }
        }
        let (lower, upper, velocity) = (joint.limit.lower, joint.limit.upper, joint.limit.velocity);
        if !(lower.is_finite() && upper.is_finite() && lower < upper) {
            return Err(format!(
                "joint `{}` has limits [{lower}, {upper}]\n  fix: give finite lower < upper in radians",
                joint.name
            ));
        }
        if !(velocity.is_finite() && velocity > 0.0) {
            return Err(format!(
                "joint `{}` has velocity limit {velocity}\n  fix: give a positive velocity in rad/s",
                joint.name
            ));
        }
        joint_of_edge.insert(edge, models.len());
        models.push(JointModel {
            name: joint.name.clone(),
            lower_rad: lower,
            upper_rad: upper,
            velocity_limit_rad_s: velocity,
        });
    }
    let count = models.len();
    let joints = models.try_into().map_err(|_| {
        format!(
            "the chain from `{}` to `{FLANGE_LINK}` has {count} revolute joints; a 6-axis arm needs {JOINT_COUNT}",
            links[tree.root].name
        )
    })?;
    Ok((joints, joint_of_edge))
}

/// Every joint as a step in tree order (parents before children), and each edge's step.
fn tree_steps(
    robot: &urdf_rs::Robot,
    tree: &JointTree,
    joint_of_edge: &HashMap<usize, usize>,
) -> Result<(Vec<Step>, HashMap<usize, usize>), String> {
    let mut steps = Vec::with_capacity(tree.edges.len());
    let mut step_of_edge = HashMap::new();
    let mut frontier = vec![tree.root];
    while let Some(parent) = frontier.pop() {
        for (edge, &(p, child)) in tree.edges.iter().enumerate() {
            if p != parent {
                continue;
            }
            let joint = &robot.joints[edge];
            let revolute = match joint_of_edge.get(&edge) {
                Some(&q) => {
                    let axis = Unit::try_new(Vector3::from(joint.axis.xyz.0), 1e-9)
                        .ok_or_else(|| format!("joint `{}` has a zero axis", joint.name))?;
                    Some((q, axis))
                }
                None if joint.joint_type == urdf_rs::JointType::Fixed => None,
                None => {
                    return Err(format!(
                        "joint `{}` moves a link off the arm's chain; only fixed joints may branch off",
                        joint.name
                    ));
                }
            };
            step_of_edge.insert(edge, steps.len());
            steps.push(Step {
                parent: p,
                child,
                origin: isometry(&joint.origin),
                revolute,
            });
            frontier.push(child);
        }
    }
    Ok((steps, step_of_edge))
}

fn primitive(geometry: &urdf_rs::Geometry) -> Result<Primitive, &'static str> {
    match geometry {
        urdf_rs::Geometry::Box { size } => Ok(Primitive::Cuboid {
            half_extents_m: Vector3::from(size.0) / 2.0,
        }),
        urdf_rs::Geometry::Cylinder { radius, length } => Ok(Primitive::Cylinder {
            radius_m: *radius,
            half_length_m: length / 2.0,
        }),
        urdf_rs::Geometry::Sphere { radius } => Ok(Primitive::Sphere { radius_m: *radius }),
        urdf_rs::Geometry::Capsule { .. } => Err("capsule"),
        urdf_rs::Geometry::Mesh { .. } => Err("mesh"),
    }
}

/// URDF `<origin xyz rpy>`: rpy are fixed-axis roll, pitch, yaw (R = Rz(y) Ry(p) Rx(r)),
/// which is nalgebra's `from_euler_angles` convention.
fn isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [r, p, yaw] = pose.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_arm_has_the_datasheet_limits() {
        let robot = RobotModel::builtin().unwrap();
        let deg = |v: f64| v.to_degrees().round();
        let limits: Vec<(f64, f64, f64)> = robot
            .joints
            .iter()
            .map(|j| {
                (
                    deg(j.lower_rad),
                    deg(j.upper_rad),
                    deg(j.velocity_limit_rad_s),
                )
            })
            .collect();
        assert_eq!(
            limits,
            [
                (-180.0, 180.0, 200.0),
                (-90.0, 110.0, 200.0),
                (-230.0, 50.0, 260.0),
                (-200.0, 200.0, 360.0),
                (-115.0, 115.0, 360.0),
                (-400.0, 400.0, 450.0)
            ]
        );
        assert_eq!(robot.links[robot.flange_link()].name, "tool0");
        assert!(robot.links.iter().filter(|l| !l.shapes.is_empty()).count() >= 7);
    }

    fn structure_error(urdf: &str) -> String {
        RobotModel::from_urdf_str(urdf, "test.urdf")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_prismatic_joint_is_refused() {
        let urdf = IRB140_URDF.replacen(
            r#"name="joint_3" type="revolute""#,
            r#"name="joint_3" type="prismatic""#,
            1,
        );
        let e = structure_error(&urdf);
        assert!(e.contains("joint `joint_3` is Prismatic"), "{e}");
    }

    #[test]
    fn a_mesh_collision_is_refused_with_the_fix() {
        let urdf = IRB140_URDF.replacen(
            r#"<collision><origin xyz="0 0 0.18" rpy="0 0 0"/><geometry><box size="0.10 0.16 0.46"/></geometry></collision>"#,
            r#"<collision><geometry><mesh filename="arm.stl"/></geometry></collision>"#,
            1,
        );
        let e = structure_error(&urdf);
        assert!(
            e.contains("link `link_2` has mesh collision geometry"),
            "{e}"
        );
    }

    #[test]
    fn a_missing_flange_is_named() {
        let urdf = IRB140_URDF.replace("tool0", "flange");
        assert!(structure_error(&urdf).contains("no link named `tool0`"));
    }

    #[test]
    fn broken_xml_is_a_parse_error() {
        let e = RobotModel::from_urdf_str("<robot name=", "x.urdf").unwrap_err();
        assert!(matches!(e, RobotModelError::Parse { .. }), "{e}");
    }
}
