//! The two-layer regrasp graph and its search (paper §III-B/C, DESIGN §6.5–6.6).
//!
//! - [`PartPlan::compute`]: per part and settings, placements, grasps and each placement's
//!   usable grasps (hand clear of table and pin). Position-independent: computed once.
//! - [`RegraspGraph::build`]: for one request, nodes for the start, the goal and every
//!   intermediate placement × yaw at the intermediate spot; two nodes are adjacent when
//!   their placements share a grasp (the first layer). The grasps shared along an edge
//!   are the second layer.
//! - [`RegraspGraph::shortest_path`]: breadth-first search over the edges still allowed.
//! - [`lazy_repair`]: the shortest path, then grasps along it that a caller's check of
//!   each pick-up and put-down passes, removing the transitions that fail until a
//!   sequence is found; [`crate::plan`] supplies the check (the arm's IK and motion).

mod grasp_set;
#[cfg(test)]
mod mesh_tests;
mod precompute;
mod search;
mod sequence;

pub use grasp_set::GraspSet;
pub use precompute::{GRASP_CLEARANCE_M, PartPlan, PartSettings, PrecomputeTimings, RestFit};
pub use search::{Banned, MomentCache, NodeKey, Search, SearchFailure, TransferKey, lazy_repair};
pub use sequence::{Moment, RegraspPlan, SearchStats, Transfer};

use std::collections::VecDeque;

use rustc_hash::FxHashSet;

use nalgebra::Isometry3;

use crate::placement::PlacementKind;

/// What a node stands for in a request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeRole {
    Start,
    Goal,
    Intermediate,
}

/// A placement of the part at one spot and yaw.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    pub role: NodeRole,
    pub kind: PlacementKind,
    /// Index into the part's planar or pin placements.
    pub placement: usize,
    /// Where the placement is: table x, y (m) and yaw (rad).
    pub spot: [f64; 3],
    /// Object frame → world.
    pub world: Isometry3<f64>,
}

/// The regrasp graph of one request.
pub struct RegraspGraph {
    pub nodes: Vec<Node>,
    pub start: usize,
    pub goal: usize,
    adjacency: Vec<Vec<usize>>,
    /// Beside each adjacency entry: the edge is still allowed. A search visits every
    /// edge of every node it reaches, so this is a flag beside the entry, not a lookup.
    allowed: Vec<Vec<bool>>,
    /// Removed edges (a < b).
    removed: FxHashSet<(usize, usize)>,
}

impl RegraspGraph {
    /// Nodes and first-layer edges. `intermediates` lists (kind, placement, spot) of every
    /// intermediate node; edges join nodes whose placements share a grasp.
    pub fn build(part: &PartPlan, start: Node, goal: Node, intermediates: Vec<Node>) -> Self {
        let mut nodes = vec![start, goal];
        nodes.extend(intermediates);
        let sets: Vec<&GraspSet> = nodes
            .iter()
            .map(|n| part.grasp_set(n.kind, n.placement))
            .collect();
        let mut adjacency = vec![Vec::new(); nodes.len()];
        for a in 0..nodes.len() {
            for b in a + 1..nodes.len() {
                if sets[a].intersects(sets[b]) {
                    adjacency[a].push(b);
                    adjacency[b].push(a);
                }
            }
        }
        Self {
            nodes,
            start: 0,
            goal: 1,
            allowed: adjacency
                .iter()
                .map(|next| vec![true; next.len()])
                .collect(),
            adjacency,
            removed: FxHashSet::default(),
        }
    }

    /// Number of edges, counting removed ones.
    pub fn edge_count(&self) -> usize {
        self.adjacency.iter().map(Vec::len).sum::<usize>() / 2
    }

    /// Every edge (a < b), removed ones included.
    pub fn edges(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.adjacency
            .iter()
            .enumerate()
            .flat_map(|(a, next)| next.iter().filter(move |&&b| a < b).map(move |&b| (a, b)))
    }

    /// Forbids the edge a–b (both directions) for later searches.
    pub fn remove_edge(&mut self, a: usize, b: usize) {
        self.removed.insert((a.min(b), a.max(b)));
        for (from, to) in [(a, b), (b, a)] {
            let Some(next) = self.adjacency.get(from) else {
                continue;
            };
            if let Some(k) = next.iter().position(|&n| n == to) {
                self.allowed[from][k] = false;
            }
        }
    }

    /// The nodes an allowed edge joins to `node`, in the order the edges were built.
    fn allowed_next(&self, node: usize) -> impl Iterator<Item = usize> + '_ {
        self.adjacency[node]
            .iter()
            .zip(&self.allowed[node])
            .filter_map(|(&next, &allowed)| allowed.then_some(next))
    }

    pub fn removed_edges(&self) -> usize {
        self.removed.len()
    }

    /// Each node's fewest edges to the goal over the allowed edges, never through the
    /// start (`usize::MAX`: no way, and for the start itself).
    pub fn hops_to_goal(&self) -> Vec<usize> {
        let mut hops = vec![usize::MAX; self.nodes.len()];
        hops[self.goal] = 0;
        let mut queue = VecDeque::from([self.goal]);
        while let Some(node) = queue.pop_front() {
            for next in self.allowed_next(node) {
                if hops[next] != usize::MAX || next == self.start {
                    continue;
                }
                hops[next] = hops[node] + 1;
                queue.push_back(next);
            }
        }
        hops
    }

    /// Fewest-edges path from start to goal over the allowed edges, start first: the
    /// breadth-first search's, each node reached from the first node that found it.
    pub fn shortest_path(&self) -> Option<Vec<usize>> {
        if self.start == self.goal {
            return Some(vec![self.start]);
        }
        let mut previous = vec![usize::MAX; self.nodes.len()];
        let mut queue = VecDeque::from([self.start]);
        previous[self.start] = self.start;
        while let Some(node) = queue.pop_front() {
            for next in self.allowed_next(node) {
                if previous[next] != usize::MAX || next == self.start {
                    continue;
                }
                previous[next] = node;
                if next == self.goal {
                    // Its predecessor is set once, here: the rest of the frontier cannot
                    // change the path. Waiting for the goal to come off the queue
                    // expanded whole layers of dense graphs (the cross on the table:
                    // 210 nodes, 21,000 edges, 30 searches a trial).
                    let mut path = vec![next];
                    let mut at = next;
                    while at != self.start {
                        at = previous[at];
                        path.push(at);
                    }
                    path.reverse();
                    return Some(path);
                }
                queue.push_back(next);
            }
        }
        None
    }
}

impl PartPlan {
    /// The usable grasps of placement `index` of `kind`.
    pub fn grasp_set(&self, kind: PlacementKind, index: usize) -> &GraspSet {
        match kind {
            PlacementKind::Planar => &self.planar_grasps[index],
            PlacementKind::Pin => &self.pin_grasps[index],
        }
    }

    pub fn placement(&self, kind: PlacementKind, index: usize) -> &crate::placement::Placement {
        match kind {
            PlacementKind::Planar => &self.planar[index],
            PlacementKind::Pin => &self.pin[index],
        }
    }
}
