//! One placement request: its ends and support mode, what can be wrong with it, its
//! regrasp graph, and the search for a sequence through that graph.

use std::time::Instant;

use super::moment;
use crate::cell::CellModel;
use crate::collision::CollisionWorld;
use crate::graph::{
    Node, NodeRole, PartPlan, RegraspGraph, RegraspPlan, Search, SearchFailure, lazy_repair,
};
use crate::grasp::Grasp;
use crate::placement::PlacementKind;

/// Which intermediate placements a request may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SupportMode {
    Planar,
    Pin,
    Mixed,
}

impl SupportMode {
    pub fn name(self) -> &'static str {
        match self {
            SupportMode::Planar => "planar",
            SupportMode::Pin => "pin",
            SupportMode::Mixed => "mixed",
        }
    }
}

/// A part resting on the table in one of its planar placements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TablePose {
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
    /// Index into the part's planar placements.
    pub placement: usize,
}

impl TablePose {
    /// Where graph node `node` has its part: its spot and placement index (of its kind).
    pub fn at(node: &Node) -> Self {
        Self {
            x_m: node.spot[0],
            y_m: node.spot[1],
            yaw_rad: node.spot[2],
            placement: node.placement,
        }
    }
}

/// One placement request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanRequest {
    pub start: TablePose,
    pub goal: TablePose,
    pub support: SupportMode,
    /// Where planar intermediate placements go; default: start + the configured offset.
    pub planar_spot_xy: Option<[f64; 2]>,
    /// What the part starts in: one of its planar placements on the table (`start` names
    /// it), or one of its pin placements (`start.placement` indexes those, and `start` is
    /// at the pin): where the cell left a part it put down on the pin.
    pub start_kind: PlacementKind,
}

/// The end of a request a problem is at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RequestEnd {
    Start,
    Goal,
}

impl RequestEnd {
    fn name(self) -> &'static str {
        match self {
            RequestEnd::Start => "start",
            RequestEnd::Goal => "goal",
        }
    }
}

/// What is wrong with a request, with the values that say so.
#[derive(Debug, Clone, PartialEq)]
pub enum InvalidRequest {
    /// The part has planar placements 0 … `count` − 1 only.
    NoSuchPlacement {
        end: RequestEnd,
        /// "planar" or "pin".
        kind: &'static str,
        placement: usize,
        object: String,
        count: usize,
    },
    /// A coordinate or the yaw is NaN or infinite.
    NotFinite { end: RequestEnd },
}

impl std::fmt::Display for InvalidRequest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InvalidRequest::NoSuchPlacement {
                end,
                kind,
                placement,
                object,
                count,
            } => write!(
                f,
                "{} placement {placement} does not exist: `{object}` has {kind} placements 0 … {}",
                end.name(),
                count.saturating_sub(1)
            ),
            InvalidRequest::NotFinite { end } => write!(f, "{} pose is not finite", end.name()),
        }
    }
}

/// Why no sequence exists.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanFailure {
    InvalidRequest(InvalidRequest),
    /// No grasp of the start placement is reachable without collision.
    StartUnreachable,
    GoalUnreachable,
    /// No chain of placements shares grasps from start to goal, before any IK.
    NoCommonGrasp,
    /// Lazy repair removed this many infeasible transitions and no path is left.
    GraphDisconnected {
        removed_edges: usize,
    },
    /// Planning took longer than the request's bound (`planner.plan_timeout_s`).
    Timeout {
        limit_s: f64,
    },
    /// The part is in the hand, and of the placements its grip can put it into (`tried`
    /// had a feasible moment) none could be reached or led on to the goal.
    NoPlaceFromHand {
        tried: usize,
    },
}

impl PlanFailure {
    pub fn code(&self) -> &'static str {
        match self {
            PlanFailure::InvalidRequest(_) => "invalid_request",
            PlanFailure::StartUnreachable => "start_unreachable",
            PlanFailure::GoalUnreachable => "goal_unreachable",
            PlanFailure::NoCommonGrasp => "no_common_grasp",
            PlanFailure::GraphDisconnected { .. } => "graph_disconnected",
            PlanFailure::Timeout { .. } => "plan_timeout",
            PlanFailure::NoPlaceFromHand { .. } => "no_place_from_hand",
        }
    }
}

impl std::fmt::Display for PlanFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlanFailure::InvalidRequest(why) => write!(f, "invalid request: {why}"),
            PlanFailure::StartUnreachable => write!(
                f,
                "start unreachable: no grasp of the start placement has a collision-free IK solution"
            ),
            PlanFailure::GoalUnreachable => write!(
                f,
                "goal unreachable: no grasp of the goal placement has a collision-free IK solution"
            ),
            PlanFailure::NoCommonGrasp => write!(
                f,
                "no common grasp: no chain of placements shares grasps from start to goal"
            ),
            PlanFailure::GraphDisconnected { removed_edges } => {
                write!(
                    f,
                    "graph disconnected after removing {removed_edges} infeasible transitions"
                )
            }
            PlanFailure::NoPlaceFromHand { tried } => write!(
                f,
                "no place from the hand: the part is held, and none of the {tried} placements its grip can put it into could be reached or led on to the goal"
            ),
            PlanFailure::Timeout { limit_s } => write!(
                f,
                "planning took longer than planner.plan_timeout_s ({limit_s} s); raise it, or ask for a simpler request (fewer yaw samples, planar only)"
            ),
        }
    }
}

impl From<SearchFailure> for PlanFailure {
    fn from(failure: SearchFailure) -> Self {
        match failure {
            SearchFailure::StartUnreachable => PlanFailure::StartUnreachable,
            SearchFailure::GoalUnreachable => PlanFailure::GoalUnreachable,
            SearchFailure::NoCommonGrasp => PlanFailure::NoCommonGrasp,
            SearchFailure::GraphDisconnected { removed_edges } => {
                PlanFailure::GraphDisconnected { removed_edges }
            }
            // The request's bound is filled in by the planner that set the deadline.
            SearchFailure::Timeout => PlanFailure::Timeout { limit_s: f64::NAN },
        }
    }
}

/// Plans `request` for `part` in `cell`, against the obstacles of `world`, within what
/// `search` carries from earlier searches of the same request: builds the request's graph,
/// then runs the graph's lazy-repair search with the motion stage's check of each
/// pick-up and put-down moment (IK, straight lines, collisions).
pub fn plan_sequence(
    part: &PartPlan,
    cell: &CellModel,
    world: &CollisionWorld,
    request: &PlanRequest,
    search: &mut Search,
) -> Result<RegraspPlan, PlanFailure> {
    let started = Instant::now();
    let graph = build_graph(part, cell, world, request)?;
    let build_ms = started.elapsed().as_secs_f64() * 1e3;
    let mut failed = Vec::new();
    let check = |node: &Node, grasp: &Grasp| {
        moment(cell, world, &part.object.solid, &node.world, grasp)
            .map_err(|why| failed.push((node.clone(), grasp.id, why)))
            .ok()
    };
    let result = lazy_repair(part, graph, build_ms, search, check);
    search.failed_moments.append(&mut failed);
    Ok(result?)
}

/// The regrasp graph of `request`: start, goal and intermediate nodes with their edges. Pin
/// placements stand on the pin of `world`, the world their moments are checked in.
pub fn build_graph(
    part: &PartPlan,
    cell: &CellModel,
    world: &CollisionWorld,
    request: &PlanRequest,
) -> Result<RegraspGraph, PlanFailure> {
    let surface = cell.fixtures.table_surface_z_m;
    let end = |pose: &crate::plan::TablePose,
               kind: PlacementKind,
               role: NodeRole,
               end: RequestEnd|
     -> Result<Node, PlanFailure> {
        let (placements, kind_name) = match kind {
            PlacementKind::Planar => (&part.planar, "planar"),
            PlacementKind::Pin => (&part.pin, "pin"),
        };
        let placement = placements.get(pose.placement).ok_or_else(|| {
            PlanFailure::InvalidRequest(InvalidRequest::NoSuchPlacement {
                end,
                kind: kind_name,
                placement: pose.placement,
                object: part.object.name.clone(),
                count: placements.len(),
            })
        })?;
        if ![pose.x_m, pose.y_m, pose.yaw_rad]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(PlanFailure::InvalidRequest(InvalidRequest::NotFinite {
                end,
            }));
        }
        Ok(Node {
            role,
            kind,
            placement: pose.placement,
            spot: [pose.x_m, pose.y_m, pose.yaw_rad],
            world: PartPlan::world_pose(placement, pose.x_m, pose.y_m, pose.yaw_rad, surface),
        })
    };
    let start = end(
        &request.start,
        request.start_kind,
        NodeRole::Start,
        RequestEnd::Start,
    )?;
    let goal = end(
        &request.goal,
        PlacementKind::Planar,
        NodeRole::Goal,
        RequestEnd::Goal,
    )?;

    let offset = cell.params.intermediate_offset_m;
    let planar_spot = request
        .planar_spot_xy
        .unwrap_or([request.start.x_m + offset[0], request.start.y_m + offset[1]]);
    let pin_spot = world.pin_xy_m();
    let yaws = cell.params.yaw_samples.max(1);
    let mut intermediates = Vec::new();
    let mut add = |kind: PlacementKind, count: usize, spot: [f64; 2]| {
        for placement in 0..count {
            for k in 0..yaws {
                let yaw = std::f64::consts::TAU * k as f64 / yaws as f64;
                let world = PartPlan::world_pose(
                    part.placement(kind, placement),
                    spot[0],
                    spot[1],
                    yaw,
                    surface,
                );
                intermediates.push(Node {
                    role: NodeRole::Intermediate,
                    kind,
                    placement,
                    spot: [spot[0], spot[1], yaw],
                    world,
                });
            }
        }
    };
    if matches!(request.support, SupportMode::Planar | SupportMode::Mixed) {
        add(PlacementKind::Planar, part.planar.len(), planar_spot);
    }
    if matches!(request.support, SupportMode::Pin | SupportMode::Mixed)
        && let Some(pin) = pin_spot
    {
        add(PlacementKind::Pin, part.pin.len(), pin);
    }
    Ok(RegraspGraph::build(part, start, goal, intermediates))
}
