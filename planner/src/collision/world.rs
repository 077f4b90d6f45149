//! The cell as obstacles for the robot, the hand and the part it carries.

use cell_config::robot::{GripperModel, LinkPoses, Primitive, RobotModel};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use parry3d::math::Pose;
use parry3d::shape::{Cuboid, Cylinder, Shape, SharedShape};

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

impl Placed {
    fn body(&self) -> Body<'_> {
        Body {
            pose: self.pose,
            shape: self.shape.as_ref(),
        }
    }
}

/// A shape at a pose, borrowed for one query.
#[derive(Clone, Copy)]
struct Body<'a> {
    pose: Pose,
    shape: &'a dyn Shape,
}

fn intersects(a: &Body, b: &Body) -> bool {
    parry3d::query::intersection_test(&a.pose, a.shape, &b.pose, b.shape)
        .map_or(true, |hit| hit.intersecting)
}

/// The robot, its hand and the fixtures as parry shapes.
pub struct CollisionWorld {
    /// (link index, shape pose in the link frame, shape).
    link_shapes: Vec<(usize, Pose, SharedShape)>,
    /// Links that never move relative to the table (not checked against it).
    static_links: Vec<usize>,
    /// Links the hand can reach (base, column, upper arm).
    proximal_links: Vec<usize>,
    /// Links a carried part can reach (also the elbow).
    forearm_links: Vec<usize>,
    gripper: GripperModel,
    table: Placed,
    /// The table lowered by `PLACE_CONTACT_M`, for the carried part.
    table_for_part: Placed,
    pin: Option<Placed>,
    pin_for_part: Option<Placed>,
    /// Where the pin stands on the table, if there is one.
    pin_xy_m: Option<[f64; 2]>,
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
    /// Distance zero without an intersection (shapes exactly touching).
    Touching,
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
        let named = |names: &[&str]| -> Vec<usize> {
            robot
                .links
                .iter()
                .enumerate()
                .filter(|(_, l)| names.contains(&l.name.as_str()))
                .map(|(i, _)| i)
                .collect()
        };
        let static_links = named(&["base_link"]);
        let proximal_links = named(&["base_link", "link_1", "link_2"]);
        let forearm_links = named(&["base_link", "link_1", "link_2", "link_3"]);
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
            proximal_links,
            forearm_links,
            gripper: gripper.clone(),
            table: slab(0.0),
            table_for_part: slab(PLACE_CONTACT_M),
            pin: pin(0.0),
            // The part leans on the pin's tip at up to the friction angle, so the flat top's rim
            // may sit up to a radius (μ ≤ 1) above the contact point.
            pin_for_part: pin(PLACE_CONTACT_M + fixtures.pin_radius_m),
            pin_xy_m: fixtures.pin_xy_m,
        }
    }

    /// Where the pin stands on the table, if this world has one.
    pub fn pin_xy_m(&self) -> Option<[f64; 2]> {
        self.pin_xy_m
    }

    /// The first collision in `situation`, or `None` when everything is clear.
    pub fn check(&self, robot: &RobotModel, situation: &Situation) -> Option<Hit> {
        let mut found = None;
        self.visit_pairs(robot, situation, &mut |hit, a, b| {
            if intersects(a, b) {
                found = Some(hit());
                true
            } else {
                false
            }
        });
        found
    }

    /// The smallest distance between anything that must not touch in `situation` (m);
    /// zero when something touches. Motion checks step by it (conservative advancement).
    pub fn clearance(&self, robot: &RobotModel, situation: &Situation) -> f64 {
        let mut nearest = f64::INFINITY;
        self.visit_pairs(robot, situation, &mut |_, a, b| {
            // The gap between the two bounding boxes never exceeds the true distance: a
            // pair whose boxes are farther apart than the nearest pair so far cannot be
            // the nearest, so its exact (GJK) distance is skipped.
            let (ba, bb) = (a.shape.compute_aabb(&a.pose), b.shape.compute_aabb(&b.pose));
            let gap = (ba.mins - bb.maxs)
                .max(bb.mins - ba.maxs)
                .max(parry3d::math::Vec3::ZERO)
                .length();
            if f64::from(gap) >= nearest {
                return false;
            }
            let d = parry3d::query::distance(&a.pose, a.shape, &b.pose, b.shape)
                .map_or(0.0, |d| f64::from(d.distance));
            nearest = nearest.min(d);
            nearest <= 0.0
        });
        nearest.max(0.0)
    }

    /// Calls `visit` for every pair that must stay apart, until it returns true.
    fn visit_pairs(&self, robot: &RobotModel, s: &Situation, visit: &mut PairVisitor) {
        let link_name = |i: usize| robot.links[i].name.clone();
        let links: Vec<(usize, Body)> = self
            .link_shapes
            .iter()
            .map(|(link, local, shape)| {
                (
                    *link,
                    Body {
                        pose: pose(s.links.get(*link)) * *local,
                        shape: shape.as_ref(),
                    },
                )
            })
            .collect();
        let table = self.table.body();
        let pin = self.pin.as_ref().map(Placed::body);
        let resting = s.resting.as_ref().map(|(part, at)| Body {
            pose: pose(at),
            shape: part.shape.as_ref(),
        });
        for (link, body) in &links {
            let l = *link;
            if !self.static_links.contains(link)
                && visit(&|| Hit::LinkTable(link_name(l)), body, &table)
            {
                return;
            }
            if let Some(pin) = &pin
                && visit(&|| Hit::LinkPin(link_name(l)), body, pin)
            {
                return;
            }
            if let Some(part) = &resting
                && visit(&|| Hit::LinkPart(link_name(l)), body, part)
            {
                return;
            }
        }
        let boxes = self.gripper.boxes(s.opening_m);
        let cuboids = boxes.map(|b| Cuboid::new(vec3(&b.half_extents_m)));
        for (b, cuboid) in boxes.iter().zip(&cuboids) {
            let hand = Body {
                pose: pose(&(s.flange * b.pose())),
                shape: cuboid,
            };
            if visit(&|| Hit::HandTable, &hand, &table) {
                return;
            }
            if let Some(pin) = &pin
                && visit(&|| Hit::HandPin, &hand, pin)
            {
                return;
            }
            if let Some(part) = &resting
                && visit(&|| Hit::HandPart, &hand, part)
            {
                return;
            }
            // The hand against the arm's proximal links (the wrist it is mounted on always
            // touches the flange).
            for (link, body) in links
                .iter()
                .filter(|(l, _)| self.proximal_links.contains(l))
            {
                let l = *link;
                if visit(&|| Hit::HandArm(link_name(l)), &hand, body) {
                    return;
                }
            }
        }
        let Some((part, at)) = &s.carried else {
            return;
        };
        let carried = Body {
            pose: pose(at),
            shape: part.shape.as_ref(),
        };
        if visit(&|| Hit::PartTable, &carried, &self.table_for_part.body()) {
            return;
        }
        if let Some(pin) = &self.pin_for_part
            && visit(&|| Hit::PartPin, &carried, &pin.body())
        {
            return;
        }
        for (link, body) in links.iter().filter(|(l, _)| self.forearm_links.contains(l)) {
            let l = *link;
            if visit(&|| Hit::PartArm(link_name(l)), &carried, body) {
                return;
            }
        }
    }
}

/// A pair visitor: (how to name the hit, one body, the other) → stop?
type PairVisitor<'v> = dyn FnMut(&dyn Fn() -> Hit, &Body, &Body) -> bool + 'v;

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
