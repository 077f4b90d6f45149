//! The regrasp search with lazy repair.

use std::collections::{HashMap, HashSet};
use std::time::Instant;

use super::moment;
use crate::cell::CellModel;
use crate::collision::CollisionWorld;
use crate::graph::{
    Moment, Node, NodeRole, PartPlan, RegraspGraph, RegraspPlan, SearchStats, Transfer,
};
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

/// One placement request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanRequest {
    pub start: TablePose,
    pub goal: TablePose,
    pub support: SupportMode,
    /// Where planar intermediate placements go; default: start + the configured offset.
    pub planar_spot_xy: Option<[f64; 2]>,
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
                placement,
                object,
                count,
            } => write!(
                f,
                "{} placement {placement} does not exist: `{object}` has planar placements 0 … {}",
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
}

impl PlanFailure {
    pub fn code(&self) -> &'static str {
        match self {
            PlanFailure::InvalidRequest(_) => "invalid_request",
            PlanFailure::StartUnreachable => "start_unreachable",
            PlanFailure::GoalUnreachable => "goal_unreachable",
            PlanFailure::NoCommonGrasp => "no_common_grasp",
            PlanFailure::GraphDisconnected { .. } => "graph_disconnected",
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
        }
    }
}

/// Checked moments of one request, kept across searches: (node, grasp) → moment or `None`.
pub type MomentCache = HashMap<(NodeKey, usize), Option<Moment>>;

/// A node named by what it is rather than its index, stable across graph rebuilds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct NodeKey {
    kind: PlacementKind,
    placement: usize,
    spot_bits: [u64; 3],
}

impl NodeKey {
    pub fn of(node: &Node) -> Self {
        Self {
            kind: node.kind,
            placement: node.placement,
            spot_bits: node.spot.map(f64::to_bits),
        }
    }
}

/// A transfer (from, to, grasp) the motion stage could not connect.
pub type TransferKey = (NodeKey, NodeKey, usize);

/// What searches for one request share: the transfers the motion stage could not connect
/// (never used again), the moments already checked (reused), and the last search's
/// counters (filled in whether or not a sequence is found: the experiments time failed
/// trials too). `Search::default()` for a fresh request.
#[derive(Debug, Default)]
pub struct Search {
    pub banned: HashSet<TransferKey>,
    pub moments: MomentCache,
    pub stats: SearchStats,
}

/// Plans `request` for `part` in `cell`, against the obstacles of `world`, within what
/// `search` carries from earlier searches of the same request.
pub fn plan_sequence(
    part: &PartPlan,
    cell: &CellModel,
    world: &CollisionWorld,
    request: &PlanRequest,
    search: &mut Search,
) -> Result<RegraspPlan, PlanFailure> {
    let started = Instant::now();
    let result = search_graph(
        part,
        cell,
        world,
        request,
        &search.banned,
        &mut search.moments,
        &mut search.stats,
    );
    if result.is_err() {
        search.stats.search_ms = ms(started) - search.stats.build_ms;
    }
    result
}

fn search_graph(
    part: &PartPlan,
    cell: &CellModel,
    world: &CollisionWorld,
    request: &PlanRequest,
    banned: &HashSet<TransferKey>,
    moments: &mut MomentCache,
    stats: &mut SearchStats,
) -> Result<RegraspPlan, PlanFailure> {
    let t = Instant::now();
    let mut graph = build_graph(part, cell, world, request)?;
    *stats = SearchStats {
        nodes: graph.nodes.len(),
        edges: graph.edge_count(),
        build_ms: ms(t),
        ..Default::default()
    };
    let t = Instant::now();
    let mut feasible = |graph: &RegraspGraph,
                        node: usize,
                        grasp: usize,
                        stats: &mut SearchStats|
     -> Option<Moment> {
        *moments
            .entry((NodeKey::of(&graph.nodes[node]), grasp))
            .or_insert_with(|| {
                stats.moments_checked += 1;
                moment(
                    cell,
                    world,
                    &part.object.solid,
                    &graph.nodes[node].world,
                    &part.grasps[grasp],
                )
                .ok()
            })
    };
    for (node, failure) in [
        (graph.start, PlanFailure::StartUnreachable),
        (graph.goal, PlanFailure::GoalUnreachable),
    ] {
        let n = &graph.nodes[node];
        let any = part
            .grasp_set(n.kind, n.placement)
            .iter()
            .any(|g| feasible(&graph, node, g, stats).is_some());
        if !any {
            return Err(failure);
        }
    }
    if graph.shortest_path().is_none() {
        return Err(PlanFailure::NoCommonGrasp);
    }
    loop {
        stats.searches += 1;
        let Some(path) = graph.shortest_path() else {
            stats.removed_edges = graph.removed_edges();
            return Err(PlanFailure::GraphDisconnected {
                removed_edges: graph.removed_edges(),
            });
        };
        let mut transfers = Vec::with_capacity(path.len() - 1);
        for pair in path.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let (na, nb) = (&graph.nodes[a], &graph.nodes[b]);
            let (ka, kb) = (NodeKey::of(na), NodeKey::of(nb));
            let shared = preferred_grasps(part, na, nb);
            let found = shared
                .into_iter()
                .filter(|g| !banned.contains(&(ka, kb, *g)))
                .find_map(|g| {
                    let pick = feasible(&graph, a, g, stats)?;
                    let place = feasible(&graph, b, g, stats)?;
                    Some(Transfer {
                        grasp: g,
                        pick,
                        place,
                    })
                });
            match found {
                Some(transfer) => transfers.push(transfer),
                None => {
                    graph.remove_edge(a, b);
                    break;
                }
            }
        }
        if transfers.len() == path.len() - 1 {
            stats.removed_edges = graph.removed_edges();
            stats.search_ms = ms(t);
            let path = path.iter().map(|&i| graph.nodes[i].clone()).collect();
            return Ok(RegraspPlan {
                path,
                transfers,
                stats: *stats,
            });
        }
    }
}

/// Grasps shared by two nodes, those approaching most steeply from above first: they keep
/// the arm away from the table and give the shortest straight-line moves.
fn preferred_grasps(part: &PartPlan, a: &Node, b: &Node) -> Vec<usize> {
    let set_a = part.grasp_set(a.kind, a.placement);
    let set_b = part.grasp_set(b.kind, b.placement);
    let mut shared: Vec<(f64, usize)> = set_a
        .intersection(set_b)
        .map(|g| {
            let approach = part.grasps[g].approach;
            let down = (a.world.rotation * approach).z + (b.world.rotation * approach).z;
            (down, g)
        })
        .collect();
    shared.sort_by(|x, y| x.0.total_cmp(&y.0));
    shared.into_iter().map(|(_, g)| g).collect()
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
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
               role: NodeRole,
               end: RequestEnd|
     -> Result<Node, PlanFailure> {
        let placement = part.planar.get(pose.placement).ok_or_else(|| {
            PlanFailure::InvalidRequest(InvalidRequest::NoSuchPlacement {
                end,
                placement: pose.placement,
                object: part.object.name.clone(),
                count: part.planar.len(),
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
            kind: PlacementKind::Planar,
            placement: pose.placement,
            spot: [pose.x_m, pose.y_m, pose.yaw_rad],
            world: PartPlan::world_pose(placement, pose.x_m, pose.y_m, pose.yaw_rad, surface),
        })
    };
    let start = end(&request.start, NodeRole::Start, RequestEnd::Start)?;
    let goal = end(&request.goal, NodeRole::Goal, RequestEnd::Goal)?;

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
