//! The cell as obstacles for the robot, the hand and the part it carries.

use cell_config::robot::{GripperModel, LinkPoses, Primitive, RobotModel};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use parry3d::math::Pose;
use parry3d::shape::{Cuboid, Cylinder, SharedShape};

use super::{SolidShape, pose, vec3};

/// Contact the carried part may make where it is put down (m): the table top and the pin
/// tip are lowered by this much for checks against the carried part.
pub const PLACE_CONTACT_M: f64 = 0.001;

/// Table slab and support pin of the cell, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fixtures {
    pub table_surface_z_m: f64,
    pub table_x_range_m: [f64; 2],
    pub table_y_range_m: [f64; 2],
    pub table_thickness_m: f64,
    /// Pin base (x, y) on the table, or `None` without a pin.
    pub pin_xy_m: Option<[f64; 2]>,
    pub pin_length_m: f64,
    pub pin_radius_m: f64,
}

struct Placed {
    pose: Pose,
    shape: SharedShape,
}

fn intersects(a: &Placed, b_pose: &Pose, b: &SharedShape) -> bool {
    parry3d::query::intersection_test(&a.pose, a.shape.as_ref(), b_pose, b.as_ref())
        .map_or(true, |hit| hit.intersecting)
}

/// The robot, its hand and the fixtures as parry shapes.
pub struct CollisionWorld {
    /// (link index, shape pose in the link frame, shape).
    link_shapes: Vec<(usize, Pose, SharedShape)>,
    /// Links that never move relative to the table (not checked against it).
    static_links: Vec<usize>,
    gripper: GripperModel,
    table: Placed,
    /// The table lowered by `PLACE_CONTACT_M`, for the carried part.
    table_for_part: Placed,
    pin: Option<Placed>,
    pin_for_part: Option<Placed>,
}

/// What is where for one check.
pub struct Situation<'a> {
    /// Link frames in the world (base offset included).
    pub links: &'a LinkPoses,
    /// Flange in the world and the jaw opening (m).
    pub flange: Isometry3<f64>,
    pub opening_m: f64,
    /// The part resting somewhere (world pose), not held.
    pub resting: Option<(&'a SolidShape, Isometry3<f64>)>,
    /// The part held by the hand (world pose).
    pub carried: Option<(&'a SolidShape, Isometry3<f64>)>,
}

/// What a check found first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Hit {
    LinkTable(String),
    LinkPin(String),
    LinkPart(String),
    HandTable,
    HandPin,
    HandPart,
    HandArm(String),
    PartTable,
    PartPin,
    PartArm(String),
}

impl CollisionWorld {
    pub fn new(robot: &RobotModel, gripper: &GripperModel, fixtures: &Fixtures) -> Self {
        let mut link_shapes = Vec::new();
        for (index, link) in robot.links.iter().enumerate() {
            for shape in &link.shapes {
                let (local, parry_shape) = primitive_shape(&shape.origin, &shape.primitive);
                link_shapes.push((index, local, parry_shape));
            }
        }
        let static_links = robot
            .links
            .iter()
            .enumerate()
            .filter(|(_, l)| l.name == "base_link")
            .map(|(i, _)| i)
            .collect();
        let slab = |lowered: f64| {
            let [x0, x1] = fixtures.table_x_range_m;
            let [y0, y1] = fixtures.table_y_range_m;
            let half = Vector3::new(
                (x1 - x0) / 2.0,
                (y1 - y0) / 2.0,
                fixtures.table_thickness_m / 2.0,
            );
            let center = Vector3::new(
                (x0 + x1) / 2.0,
                (y0 + y1) / 2.0,
                fixtures.table_surface_z_m - lowered - half.z,
            );
            Placed {
                pose: pose(&Isometry3::translation(center.x, center.y, center.z)),
                shape: SharedShape::new(Cuboid::new(vec3(&half))),
            }
        };
        let pin = |shortened: f64| {
            fixtures.pin_xy_m.map(|[x, y]| {
                let half = (fixtures.pin_length_m - shortened) / 2.0;
                // parry cylinders stand along y; turn them upright.
                let upright = Isometry3::from_parts(
                    Translation3::new(x, y, fixtures.table_surface_z_m + half),
                    UnitQuaternion::from_axis_angle(
                        &Vector3::x_axis(),
                        std::f64::consts::FRAC_PI_2,
                    ),
                );
                Placed {
                    pose: pose(&upright),
                    shape: SharedShape::new(Cylinder::new(
                        half as f32,
                        fixtures.pin_radius_m as f32,
                    )),
                }
            })
        };
        Self {
            link_shapes,
            static_links,
            gripper: gripper.clone(),
            table: slab(0.0),
            table_for_part: slab(PLACE_CONTACT_M),
            pin: pin(0.0),
            pin_for_part: pin(PLACE_CONTACT_M),
        }
    }

    /// The first collision in `situation`, or `None` when everything is clear.
    pub fn check(&self, robot: &RobotModel, situation: &Situation) -> Option<Hit> {
        let link_name = |i: usize| robot.links[i].name.clone();
        let placed_links: Vec<(usize, Placed)> = self
            .link_shapes
            .iter()
            .map(|(link, local, shape)| {
                (
                    *link,
                    Placed {
                        pose: pose(situation.links.get(*link)) * *local,
                        shape: shape.clone(),
                    },
                )
            })
            .collect();
        for (link, placed) in &placed_links {
            if !self.static_links.contains(link)
                && intersects(placed, &self.table.pose, &self.table.shape)
            {
                return Some(Hit::LinkTable(link_name(*link)));
            }
            if let Some(pin) = &self.pin {
                if intersects(placed, &pin.pose, &pin.shape) {
                    return Some(Hit::LinkPin(link_name(*link)));
                }
            }
            if let Some((part, at)) = &situation.resting {
                if intersects(placed, &pose(at), &part_shape(part)) {
                    return Some(Hit::LinkPart(link_name(*link)));
                }
            }
        }
        self.check_hand(situation, &placed_links, &link_name)
            .or_else(|| self.check_carried(situation, &placed_links, &link_name))
    }

    fn check_hand(
        &self,
        s: &Situation,
        links: &[(usize, Placed)],
        link_name: &dyn Fn(usize) -> String,
    ) -> Option<Hit> {
        for b in self.gripper.boxes(s.opening_m) {
            let hand = Placed {
                pose: pose(&(s.flange * b.pose())),
                shape: SharedShape::new(Cuboid::new(vec3(&b.half_extents_m))),
            };
            if intersects(&hand, &self.table.pose, &self.table.shape) {
                return Some(Hit::HandTable);
            }
            if let Some(pin) = &self.pin {
                if intersects(&hand, &pin.pose, &pin.shape) {
                    return Some(Hit::HandPin);
                }
            }
            if let Some((part, at)) = &s.resting {
                if intersects(&hand, &pose(at), &part_shape(part)) {
                    return Some(Hit::HandPart);
                }
            }
            // The hand against the arm's proximal links (the wrist it is mounted on is not
            // checked: it always touches the flange).
            for (link, placed) in links.iter().filter(|(l, _)| *l <= 2) {
                if intersects(&hand, &placed.pose, &placed.shape) {
                    return Some(Hit::HandArm(link_name(*link)));
                }
            }
        }
        None
    }

    fn check_carried(
        &self,
        s: &Situation,
        links: &[(usize, Placed)],
        link_name: &dyn Fn(usize) -> String,
    ) -> Option<Hit> {
        let (part, at) = s.carried.as_ref()?;
        let shape = part_shape(part);
        let at = pose(at);
        if intersects(&self.table_for_part, &at, &shape) {
            return Some(Hit::PartTable);
        }
        if let Some(pin) = &self.pin_for_part {
            if intersects(pin, &at, &shape) {
                return Some(Hit::PartPin);
            }
        }
        for (link, placed) in links.iter().filter(|(l, _)| *l <= 3) {
            if intersects(placed, &at, &shape) {
                return Some(Hit::PartArm(link_name(*link)));
            }
        }
        None
    }
}

fn part_shape(part: &SolidShape) -> SharedShape {
    part.shape.clone()
}

/// A URDF primitive as a parry shape and its pose in the link frame.
fn primitive_shape(origin: &Isometry3<f64>, primitive: &Primitive) -> (Pose, SharedShape) {
    match *primitive {
        Primitive::Cuboid { half_extents_m } => (
            pose(origin),
            SharedShape::new(Cuboid::new(vec3(&half_extents_m))),
        ),
        Primitive::Sphere { radius_m } => (pose(origin), SharedShape::ball(radius_m as f32)),
        Primitive::Cylinder {
            radius_m,
            half_length_m,
        } => {
            // URDF cylinders run along z, parry's along y.
            let z_to_y =
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
            (
                pose(&(origin * z_to_y)),
                SharedShape::new(Cylinder::new(half_length_m as f32, radius_m as f32)),
            )
        }
    }
}
