//! The cell as obstacles for the robot, the hand and the part it carries.

use cell_robot::{GripperModel, JOINT_COUNT, LinkPoses, Primitive, RobotModel};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::shape::{Cuboid, Cylinder, SharedShape};

use super::{SolidShape, vec3};
use bodies::{Body, Placed, bounds_gap, boxes_gap, distance, intersects};

mod bodies;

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

/// The robot, its hand and the fixtures as parry shapes.
pub struct CollisionWorld {
    /// (link index, shape pose in the link frame, shape).
    link_shapes: Vec<(usize, Isometry3<f64>, SharedShape)>,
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
    /// The joints that move each link (and, for the flange, the hand and a held part).
    link_joints: Vec<Moving>,
    flange_link: usize,
}

/// Which joints move a body, or move two bodies relative to one another.
pub type Moving = [bool; JOINT_COUNT];

/// Joint axes in the world: a point on each and its unit direction.
pub type Axes = [(Point3<f64>, Vector3<f64>); JOINT_COUNT];

/// Joints that move `a` and `b` relative to one another: those only one of them follows.
fn relative(a: &Moving, b: &Moving) -> Moving {
    std::array::from_fn(|i| a[i] != b[i])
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
                at: Isometry3::translation(center.x, center.y, center.z),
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
                    at: upright,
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
            link_joints: robot.joints_moving_links(),
            flange_link: robot.flange_link(),
        }
    }

    /// Where the pin stands on the table, if this world has one.
    pub fn pin_xy_m(&self) -> Option<[f64; 2]> {
        self.pin_xy_m
    }

    /// The first collision in `situation`, or `None` when everything is clear.
    pub fn check(&self, robot: &RobotModel, situation: &Situation) -> Option<Hit> {
        let mut found = None;
        self.visit_pairs(robot, situation, &mut |hit, _, a, b| {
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
    /// zero when something touches: every pair measured, the reference the sweeps of
    /// [`CollisionWorld::pair_clearances`] are tested against.
    pub fn clearance(&self, robot: &RobotModel, situation: &Situation) -> f64 {
        let mut nearest = f64::INFINITY;
        self.visit_pairs(robot, situation, &mut |_, _, a, b| {
            // The gap between the two bounding boxes never exceeds the true distance: a
            // pair whose boxes are farther apart than the nearest pair so far cannot be
            // the nearest, so its exact distance is skipped.
            let gap = bounds_gap(a, b);
            if gap >= nearest {
                return false;
            }
            // Both are lower bounds of the true distance (the part's is capped).
            let d = distance(a, b).max(gap);
            nearest = nearest.min(d);
            nearest <= 0.0
        });
        nearest.max(0.0)
    }

    /// For each pair that must stay apart, in a fixed order (the same for every situation
    /// with the same parts): the joints that move its two bodies relative to one another.
    pub fn pair_joints(&self, robot: &RobotModel, situation: &Situation) -> Vec<Moving> {
        let mut pairs = Vec::new();
        self.visit_pairs(robot, situation, &mut |_, moving, _, _| {
            pairs.push(moving);
            false
        });
        pairs
    }

    /// Lower bounds of the distances of the pairs `due` names (indices as in
    /// [`CollisionWorld::pair_joints`]) into `out` (m; others untouched). Stops at the
    /// first pair that touches and returns true. A pair whose bounding boxes are at
    /// least [`FAR_ENOUGH_M`] apart gets that gap, not its exact distance.
    ///
    /// With `reach` (the joint axes in the world, a point and a unit direction each, and
    /// one row per pair), also how far each pair's moving body reaches from each axis
    /// (m), in the same pass.
    pub fn pair_clearances(
        &self,
        robot: &RobotModel,
        situation: &Situation,
        due: &dyn Fn(usize) -> bool,
        out: &mut [f64],
        mut reach: Option<(&Axes, &mut [[f64; JOINT_COUNT]])>,
    ) -> bool {
        let mut index = 0;
        let mut touching = false;
        self.visit_pairs(robot, situation, &mut |_, _, moved, other| {
            let p = index;
            index += 1;
            let wanted = due(p);
            if !wanted && reach.is_none() {
                return false;
            }
            let moved_bounds = moved.bounds();
            if let Some((axes, rows)) = reach.as_mut() {
                let (lo, hi) = moved_bounds;
                let center = (lo + hi) / 2.0;
                let radius = (hi - lo).norm() / 2.0;
                rows[p] = axes.map(|(point, dir)| {
                    let offset = center - point.coords;
                    (offset - dir * offset.dot(&dir)).norm() + radius
                });
            }
            if !wanted {
                return false;
            }
            let gap = boxes_gap(moved_bounds, other.bounds());
            let d = if gap >= FAR_ENOUGH_M {
                gap
            } else {
                distance(moved, other).max(gap)
            };
            out[p] = d.max(0.0);
            touching = d <= 0.0;
            touching
        });
        touching
    }

    /// Calls `visit` for every pair that must stay apart, until it returns true.
    fn visit_pairs(&self, robot: &RobotModel, s: &Situation, visit: &mut PairVisitor) {
        let link_name = |i: usize| robot.links[i].name.clone();
        let moved = |link: usize| self.link_joints[link];
        let hand_moved = moved(self.flange_link);
        let links: Vec<(usize, Body)> = self
            .link_shapes
            .iter()
            .map(|(link, local, shape)| {
                (
                    *link,
                    Body::shape(s.links.get(*link) * local, shape.as_ref()),
                )
            })
            .collect();
        let table = self.table.body();
        let pin = self.pin.as_ref().map(Placed::body);
        let resting = s.resting.as_ref().map(|(part, at)| Body::part(part, *at));
        for (link, body) in &links {
            let l = *link;
            if !self.static_links.contains(link)
                && visit(&|| Hit::LinkTable(link_name(l)), moved(l), body, &table)
            {
                return;
            }
            if let Some(pin) = &pin
                && visit(&|| Hit::LinkPin(link_name(l)), moved(l), body, pin)
            {
                return;
            }
            if let Some(part) = &resting
                && visit(&|| Hit::LinkPart(link_name(l)), moved(l), body, part)
            {
                return;
            }
        }
        let boxes = self.gripper.boxes(s.opening_m);
        let cuboids = boxes.map(|b| Cuboid::new(vec3(&b.half_extents_m)));
        for (b, cuboid) in boxes.iter().zip(&cuboids) {
            let hand = Body::shape(s.flange * b.pose(), cuboid);
            if visit(&|| Hit::HandTable, hand_moved, &hand, &table) {
                return;
            }
            if let Some(pin) = &pin
                && visit(&|| Hit::HandPin, hand_moved, &hand, pin)
            {
                return;
            }
            if let Some(part) = &resting
                && visit(&|| Hit::HandPart, hand_moved, &hand, part)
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
                if visit(
                    &|| Hit::HandArm(link_name(l)),
                    relative(&hand_moved, &moved(l)),
                    &hand,
                    body,
                ) {
                    return;
                }
            }
        }
        let Some((part, at)) = &s.carried else {
            return;
        };
        let carried = Body::part(part, *at);
        if visit(
            &|| Hit::PartTable,
            hand_moved,
            &carried,
            &self.table_for_part.body(),
        ) {
            return;
        }
        if let Some(pin) = &self.pin_for_part
            && visit(&|| Hit::PartPin, hand_moved, &carried, &pin.body())
        {
            return;
        }
        for (link, body) in links.iter().filter(|(l, _)| self.forearm_links.contains(l)) {
            let l = *link;
            if visit(
                &|| Hit::PartArm(link_name(l)),
                relative(&hand_moved, &moved(l)),
                &carried,
                body,
            ) {
                return;
            }
        }
    }
}

/// A pair visitor: (how to name the hit, the joints that move the two bodies relative
/// to one another, the body those joints move (a link, the hand, the carried part), the
/// other (a fixture, the resting part, or a link nearer the base)) → stop?
type PairVisitor<'v> = dyn FnMut(&dyn Fn() -> Hit, Moving, &Body, &Body) -> bool + 'v;

/// Bounding boxes this far apart (m) are distance enough for a sweep: the pair is
/// measured again after its bodies have moved that far relative to one another, with
/// no exact query in between.
pub const FAR_ENOUGH_M: f64 = 0.05;

/// A URDF primitive as a parry shape and its pose in the link frame.
fn primitive_shape(
    origin: &Isometry3<f64>,
    primitive: &Primitive,
) -> (Isometry3<f64>, SharedShape) {
    match *primitive {
        Primitive::Cuboid { half_extents_m } => (
            *origin,
            SharedShape::new(Cuboid::new(vec3(&half_extents_m))),
        ),
        Primitive::Sphere { radius_m } => (*origin, SharedShape::ball(radius_m as f32)),
        Primitive::Cylinder {
            radius_m,
            half_length_m,
        } => {
            // URDF cylinders run along z, parry's along y.
            let z_to_y =
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
            (
                origin * z_to_y,
                SharedShape::new(Cylinder::new(half_length_m as f32, radius_m as f32)),
            )
        }
    }
}
