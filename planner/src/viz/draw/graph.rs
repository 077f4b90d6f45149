//! The regrasp graphs in rerun: a request's graph as its search saw it, the chosen path in
//! colour (`graph/<arm>`), and an object's placements joined where they share a grasp
//! (`graph/object`, for `planner inspect`). The graph half of [`super::Drawer`].

use super::style::{CHOSEN, PIN_NODE, PLANAR, node_name};
use super::{Drawer, LogResult};
use crate::graph::{Node, NodeRole, PartPlan};
use crate::placement::PlacementKind;
use crate::plan::{NodeKey, build_graph};
use crate::viz::view::PlanView;

impl Drawer {
    /// The request's graph as the search saw it before any repair; the chosen path's nodes
    /// and edges in colour.
    pub(super) fn graph(&self, view: &PlanView<'_>) -> LogResult {
        let part = &view.report.part;
        let Ok(graph) = build_graph(part, view.cell, &view.cell.world, view.request) else {
            return Ok(());
        };
        let path: Vec<NodeKey> = view
            .report
            .plan
            .as_ref()
            .map(|p| p.path.iter().map(NodeKey::of).collect())
            .unwrap_or_default();
        let on_path = |i: usize| path.iter().position(|k| *k == NodeKey::of(&graph.nodes[i]));
        let ids: Vec<String> = (0..graph.nodes.len()).map(|i| format!("n{i}")).collect();
        // Full labels on the path only: a request's graph has hundreds of nodes.
        let labels = node_labels(&graph.nodes, on_path);
        let colors: Vec<[u8; 4]> = (0..graph.nodes.len())
            .map(|i| {
                if on_path(i).is_some() {
                    CHOSEN
                } else if graph.nodes[i].kind == PlacementKind::Pin {
                    PIN_NODE
                } else {
                    PLANAR
                }
            })
            .collect();
        let columns = part.planar.len().max(part.pin.len()).max(1) as f32;
        let positions = layered_positions(&graph.nodes, columns);
        let radii: Vec<f32> = (0..graph.nodes.len())
            .map(|i| if on_path(i).is_some() { 9.0 } else { 5.0 })
            .collect();
        let entity = format!("graph/{}", view.arm);
        self.stream.log(
            entity.as_str(),
            &rerun::GraphNodes::new(ids.clone())
                .with_positions(positions)
                .with_labels(labels)
                .with_colors(colors)
                .with_radii(radii),
        )?;
        let edges: Vec<(String, String)> = graph
            .edges()
            .map(|(a, b)| (ids[a].clone(), ids[b].clone()))
            .collect();
        self.stream.log(
            entity.as_str(),
            &rerun::GraphEdges::new(edges).with_undirected_edges(),
        )?;
        // The chosen path on its own, start to goal.
        let chosen: Vec<usize> = (0..graph.nodes.len())
            .filter_map(|i| on_path(i).map(|k| (k, i)))
            .collect::<std::collections::BTreeMap<_, _>>()
            .into_values()
            .collect();
        let path_edges: Vec<(String, String)> = chosen
            .windows(2)
            .map(|w| (ids[w[0]].clone(), ids[w[1]].clone()))
            .collect();
        self.stream.log(
            format!("{entity}/path"),
            &rerun::GraphEdges::new(path_edges).with_directed_edges(),
        )
    }

    /// Placements of `kinds` as nodes (planar top row, pin bottom row), an edge where two
    /// placements share a usable grasp.
    pub(super) fn object_graph(&self, part: &PartPlan, kinds: &[PlacementKind]) -> LogResult {
        let mut nodes: Vec<(PlacementKind, usize)> = Vec::new();
        for &kind in kinds {
            let count = match kind {
                PlacementKind::Planar => part.planar.len(),
                PlacementKind::Pin => part.pin.len(),
            };
            nodes.extend((0..count).map(|i| (kind, i)));
        }
        let ids: Vec<String> = nodes.iter().map(|&(k, i)| node_name(k, i)).collect();
        let positions: Vec<[f32; 2]> = nodes
            .iter()
            .map(|&(k, i)| {
                let row = if k == PlacementKind::Pin { 120.0 } else { 0.0 };
                [i as f32 * 60.0, row]
            })
            .collect();
        let colors: Vec<[u8; 4]> = nodes
            .iter()
            .map(|&(k, _)| {
                if k == PlacementKind::Pin {
                    PIN_NODE
                } else {
                    PLANAR
                }
            })
            .collect();
        self.stream.log_static(
            "graph/object",
            &rerun::GraphNodes::new(ids.clone())
                .with_positions(positions)
                .with_labels(ids.clone())
                .with_colors(colors),
        )?;
        let mut edges = Vec::new();
        for a in 0..nodes.len() {
            for b in a + 1..nodes.len() {
                let (ka, ia) = nodes[a];
                let (kb, ib) = nodes[b];
                if part.grasp_set(ka, ia).intersects(part.grasp_set(kb, ib)) {
                    edges.push((ids[a].clone(), ids[b].clone()));
                }
            }
        }
        self.stream.log_static(
            "graph/object",
            &rerun::GraphEdges::new(edges).with_undirected_edges(),
        )?;
        self.stream.log_static(
            "graph/object/legend",
            &rerun::TextDocument::new(format!(
                "{}: {} planar and {} pin placements, {} grasps. P = planar, Q = pin; an edge joins two placements that share a usable grasp.",
                part.object.name,
                part.planar.len(),
                part.pin.len(),
                part.grasps.len(),
            )),
        )
    }
}

/// Each node's label: its placement, with the spot and yaw for an intermediate node on
/// the chosen path (`on_path` gives its place there).
fn node_labels(nodes: &[Node], on_path: impl Fn(usize) -> Option<usize>) -> Vec<String> {
    nodes
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let name = node_name(n.kind, n.placement);
            match (n.role, on_path(i)) {
                (NodeRole::Start, _) => format!("start {name}"),
                (NodeRole::Goal, _) => format!("goal {name}"),
                (NodeRole::Intermediate, Some(_)) => format!(
                    "{name} @ {:.2},{:.2} {:.0}°",
                    n.spot[0],
                    n.spot[1],
                    n.spot[2].to_degrees()
                ),
                (NodeRole::Intermediate, None) => name,
            }
        })
        .collect()
}

/// Start left, goal right; intermediate placements in `columns` columns by placement,
/// rows by yaw, planar above and pin below, like the paper's layered graph.
fn layered_positions(nodes: &[Node], columns: f32) -> Vec<[f32; 2]> {
    nodes
        .iter()
        .map(|n| match n.role {
            NodeRole::Start => [0.0, 0.0],
            NodeRole::Goal => [80.0 * (columns + 1.0), 0.0],
            NodeRole::Intermediate => {
                let row = (n.spot[2].to_degrees().rem_euclid(360.0) / 45.0).round() as f32;
                let side = if n.kind == PlacementKind::Pin {
                    1.0
                } else {
                    -1.0
                };
                [
                    80.0 * (n.placement as f32 + 1.0),
                    side * (60.0 + 30.0 * row),
                ]
            }
        })
        .collect()
}
