//! The lazy-repair search (paper §III-C): the shortest path of placements first, then a
//! grasp for each transfer along it whose pick-up and put-down moments the caller's check
//! passes; a transfer with none loses its edge and the search runs again, until a
//! sequence is found or the graph falls apart. The check (IK, motion, collision) is the
//! caller's, so the graph knows nothing of the arm.

use rustc_hash::{FxHashMap, FxHashSet};
use std::time::Instant;

use super::{Moment, Node, PartPlan, RegraspGraph, RegraspPlan, SearchStats, Transfer};
use crate::grasp::Grasp;
use crate::placement::PlacementKind;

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

/// Checked moments of one request, kept across searches: (node, grasp) → moment or `None`.
/// Looked up only, never iterated: a fast hash (Fx) where the default one (SipHash) was
/// a few per cent of an experiment trial.
pub type MomentCache = FxHashMap<(NodeKey, usize), Option<Moment>>;

/// A transfer (from, to, grasp) the motion stage could not connect.
pub type TransferKey = (NodeKey, NodeKey, usize);

/// Transfers never to be used again, looked up only.
pub type Banned = FxHashSet<TransferKey>;

/// What searches for one request share: the transfers the motion stage could not connect
/// (never used again), the moments already checked (reused), and the last search's
/// counters (filled in whether or not a sequence is found: the experiments time failed
/// trials too). `Search::default()` for a fresh request.
#[derive(Debug, Default)]
pub struct Search {
    pub banned: Banned,
    pub moments: MomentCache,
    pub stats: SearchStats,
    /// The search gives up (`Timeout`) once this has passed, checked before each
    /// moment check (the unit of its work) and each pass of the repair.
    pub deadline: Option<Instant>,
    /// What the searches tried and dropped, in order: transfers whose edge the repair
    /// removed (no shared grasp passed at both ends) ...
    pub removed: Vec<(Node, Node)>,
    /// ... and the grasps whose moment at a node failed, with why (the caller's check
    /// fills this in).
    pub failed_moments: Vec<(Node, usize, crate::plan::MomentFailure)>,
}

/// Why the search found no sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchFailure {
    /// No grasp of the start node passes the check.
    StartUnreachable,
    GoalUnreachable,
    /// No chain of nodes shares grasps from start to goal, before any check.
    NoCommonGrasp,
    /// Lazy repair removed this many transitions and no path is left.
    GraphDisconnected {
        removed_edges: usize,
    },
    /// The deadline passed before the search ended.
    Timeout,
}

/// Searches `graph` (built in `build_ms`) for a sequence, with `check` deciding whether
/// the arm can hold `part` by a grasp at a node (`None`: it cannot). Checks are cached in
/// `search`, and its banned transfers are never used.
pub fn lazy_repair(
    part: &PartPlan,
    mut graph: RegraspGraph,
    build_ms: f64,
    search: &mut Search,
    mut check: impl FnMut(&Node, &Grasp) -> Option<Moment>,
) -> Result<RegraspPlan, SearchFailure> {
    let started = Instant::now();
    search.stats = SearchStats {
        nodes: graph.nodes.len(),
        edges: graph.edge_count(),
        build_ms,
        ..Default::default()
    };
    let result = repair(part, &mut graph, search, &mut check);
    let stats = &mut search.stats;
    stats.removed_edges = graph.removed_edges();
    stats.search_ms = started.elapsed().as_secs_f64() * 1e3;
    let transfers = result?;
    let path = transfers
        .0
        .iter()
        .map(|&i| graph.nodes[i].clone())
        .collect();
    Ok(RegraspPlan {
        path,
        transfers: transfers.1,
        stats: *stats,
    })
}

/// The loop of [`lazy_repair`]: the path's node indices and its transfers.
fn repair(
    part: &PartPlan,
    graph: &mut RegraspGraph,
    search: &mut Search,
    check: &mut impl FnMut(&Node, &Grasp) -> Option<Moment>,
) -> Result<(Vec<usize>, Vec<Transfer>), SearchFailure> {
    let Search {
        banned,
        moments,
        stats,
        deadline,
        removed,
        ..
    } = search;
    let deadline = *deadline;
    let late = || deadline.is_some_and(|d| Instant::now() >= d);
    // A moment not checked for want of time counts as infeasible here and is not cached;
    // the search ends with `Timeout` at its next pass.
    let mut feasible = |graph: &RegraspGraph,
                        node: usize,
                        grasp: usize,
                        stats: &mut SearchStats|
     -> Option<Moment> {
        let key = (NodeKey::of(&graph.nodes[node]), grasp);
        if let Some(known) = moments.get(&key) {
            return *known;
        }
        if late() {
            return None;
        }
        stats.moments_checked += 1;
        *moments
            .entry(key)
            .or_insert_with(|| check(&graph.nodes[node], &part.grasps[grasp]))
    };
    for (node, failure) in [
        (graph.start, SearchFailure::StartUnreachable),
        (graph.goal, SearchFailure::GoalUnreachable),
    ] {
        let n = &graph.nodes[node];
        let any = part
            .grasp_set(n.kind, n.placement)
            .iter()
            .any(|g| feasible(graph, node, g, stats).is_some());
        if late() {
            return Err(SearchFailure::Timeout);
        }
        if !any {
            return Err(failure);
        }
    }
    if graph.shortest_path().is_none() {
        return Err(SearchFailure::NoCommonGrasp);
    }
    loop {
        if late() {
            return Err(SearchFailure::Timeout);
        }
        stats.searches += 1;
        let Some(path) = graph.shortest_path() else {
            return Err(SearchFailure::GraphDisconnected {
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
                    let pick = feasible(graph, a, g, stats)?;
                    let place = feasible(graph, b, g, stats)?;
                    Some(Transfer {
                        grasp: g,
                        pick,
                        place,
                    })
                });
            match found {
                Some(transfer) => transfers.push(transfer),
                None => {
                    removed.push((na.clone(), nb.clone()));
                    graph.remove_edge(a, b);
                    break;
                }
            }
        }
        if transfers.len() == path.len() - 1 {
            return Ok((path, transfers));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{PlanRequest, SupportMode, TablePose, build_graph, test_cell};

    /// Start in planar placement 0, goal in 1, at the workspace centre, planar and pin
    /// intermediates beside it.
    fn graph_of(object: &str) -> (PartPlan, RegraspGraph) {
        let (part, cell) = test_cell(object);
        let at = |placement| TablePose {
            x_m: 0.5,
            y_m: 0.0,
            yaw_rad: 0.0,
            placement,
        };
        let request = PlanRequest {
            start: at(0),
            goal: at(1),
            support: SupportMode::Mixed,
            planar_spot_xy: Some([0.5, 0.2]),
            start_kind: crate::placement::PlacementKind::Planar,
        };
        let world = cell.with_pin_at(Some([0.5, -0.2]));
        let graph = build_graph(&part, &cell, &world, &request).expect("graph");
        (part, graph)
    }

    /// A check that passes every moment (the arm is not asked).
    fn anything(_: &Node, _: &Grasp) -> Option<Moment> {
        Some(Moment {
            retreat: [0.0; 6],
            grasp: [0.0; 6],
            lift: [0.0; 6],
        })
    }

    #[test]
    fn with_every_moment_feasible_the_shortest_path_is_taken_with_shared_grasps() {
        let (part, graph) = graph_of("l");
        let shortest = graph.shortest_path().expect("a path").len();
        let plan = lazy_repair(&part, graph, 0.0, &mut Search::default(), anything).unwrap();
        assert_eq!(plan.path.len(), shortest);
        assert_eq!(plan.transfers.len(), shortest - 1);
        assert_eq!(plan.stats.removed_edges, 0);
        for (k, t) in plan.transfers.iter().enumerate() {
            let (a, b) = (&plan.path[k], &plan.path[k + 1]);
            assert!(part.grasp_set(a.kind, a.placement).contains(t.grasp));
            assert!(part.grasp_set(b.kind, b.placement).contains(t.grasp));
        }
    }

    #[test]
    fn a_start_no_grasp_of_which_passes_is_unreachable() {
        let (part, graph) = graph_of("l");
        let start = graph.nodes[graph.start].clone();
        let result = lazy_repair(&part, graph, 0.0, &mut Search::default(), |n, g| {
            (NodeKey::of(n) != NodeKey::of(&start)).then(|| anything(n, g))?
        });
        assert_eq!(result.unwrap_err(), SearchFailure::StartUnreachable);
    }

    #[test]
    fn failing_intermediates_are_repaired_around_and_checks_are_cached() {
        let (part, graph) = graph_of("l");
        let (start, goal) = (graph.start, graph.goal);
        let ends = [
            NodeKey::of(&graph.nodes[start]),
            NodeKey::of(&graph.nodes[goal]),
        ];
        let only_ends =
            |n: &Node, g: &Grasp| ends.contains(&NodeKey::of(n)).then(|| anything(n, g))?;
        let mut search = Search::default();
        let first = lazy_repair(&part, graph_of("l").1, 0.0, &mut search, only_ends);
        let checked = search.stats.moments_checked;
        assert!(checked > 0);
        match &first {
            Ok(plan) => assert_eq!(plan.regrasps(), 0, "an intermediate was used"),
            Err(failure) => assert!(
                matches!(failure, SearchFailure::GraphDisconnected { removed_edges } if *removed_edges > 0),
                "{failure:?}"
            ),
        }
        // The same request again: every moment it needs is in the cache already.
        let again = lazy_repair(&part, graph, 0.0, &mut search, |_, _| {
            panic!("a cached moment was checked again")
        });
        assert_eq!(search.stats.moments_checked, 0);
        assert_eq!(again.is_ok(), first.is_ok());
    }

    #[test]
    fn a_banned_transfer_is_never_used() {
        let (part, graph) = graph_of("l");
        let mut search = Search::default();
        let plan = lazy_repair(&part, graph, 0.0, &mut search, anything).unwrap();
        let banned = (
            NodeKey::of(&plan.path[0]),
            NodeKey::of(&plan.path[1]),
            plan.transfers[0].grasp,
        );
        let mut search = Search::default();
        search.banned.insert(banned);
        let again = lazy_repair(&part, graph_of("l").1, 0.0, &mut search, anything)
            .expect("another grasp or path serves the request");
        for (k, t) in again.transfers.iter().enumerate() {
            let key = (
                NodeKey::of(&again.path[k]),
                NodeKey::of(&again.path[k + 1]),
                t.grasp,
            );
            assert_ne!(key, banned);
        }
    }
}
