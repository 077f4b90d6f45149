//! Planning from the hand: a request for a part the hand holds now (a task stopped while it
//! carried it) begins with a place. The search starts from the grip as measured: the first
//! placement is one that grip can put the part into, the goal itself first and then the
//! others by how few steps they are from the goal; from there on it is the usual search.

use std::sync::Arc;
use std::time::Instant;

use nalgebra::Isometry3;

use super::{
    PlanFailure, PlanReport, PlanRequest, RegraspPlan, Rejections, RequestPlanner, RequestTimings,
    TablePose, build_graph, moment,
};
use crate::graph::{Moment, Node, NodeRole, PartPlan, RegraspGraph, SearchStats};
use crate::grasp::Grasp;
use crate::kinematics::Joints;
use crate::motion::{Hold, MotionPlan, generate_motion};
use crate::object::ObjectError;
use crate::placement::PlacementKind;

/// How many first placements (each with a feasible moment of the grip) are tried before
/// the request fails `no_place_from_hand`: each costs a search of its own.
pub const FIRST_PLACES: usize = 8;

impl RequestPlanner {
    /// Plans `request` for the part the hand holds now: the arm at joints `q`, the part at
    /// `part_world` (as the arm's state has them). The plan's first move carries the part
    /// to `plan.path[0]` and puts it down there; the motion then runs the usual plan from
    /// that placement (none when it is the goal). `request.start` only places the
    /// intermediate spot (its configured offset from the part) unless the request names
    /// it. Fails `no_place_from_hand` when no placement the grip reaches leads on.
    pub fn plan_held(
        &mut self,
        object: &str,
        scale: f64,
        request: &PlanRequest,
        q: &Joints,
        part_world: &Isometry3<f64>,
    ) -> Result<PlanReport, ObjectError> {
        let t = Instant::now();
        let deadline = self.plan_timeout.map(|limit| t + limit);
        let (part, precompute_ms) = self.part(object, scale)?;
        let offset = self.cell.params.intermediate_offset_m;
        let spot = request
            .planar_spot_xy
            .unwrap_or([request.start.x_m + offset[0], request.start.y_m + offset[1]]);
        // The graph of the request with a stand-in start (never used): its goal and
        // intermediate nodes are the candidates, and its edges say how far each is from
        // the goal.
        let stand_in = PlanRequest {
            start: TablePose {
                placement: 0,
                ..request.start
            },
            start_kind: PlacementKind::Planar,
            planar_spot_xy: Some(spot),
            ..*request
        };
        let mut rejected = Rejections::default();
        let failed = |plan: Result<RegraspPlan, PlanFailure>, rejected, t: Instant| PlanReport {
            part: part.clone(),
            plan,
            motion: None,
            timings: RequestTimings {
                precompute_ms,
                total_ms: t.elapsed().as_secs_f64() * 1e3,
                ..RequestTimings::default()
            },
            rejected,
            from_hand: true,
        };
        let built = Instant::now();
        let graph = match build_graph(&part, &self.cell, &self.cell.world, &stand_in) {
            Ok(graph) => graph,
            Err(e) => return Ok(failed(Err(e), rejected, t)),
        };
        let graph_build_ms = built.elapsed().as_secs_f64() * 1e3;
        let Some(hold) = Hold::new(&part, &self.cell, &self.cell.world, q, part_world) else {
            let none = Err(PlanFailure::NoPlaceFromHand { tried: 0 });
            return Ok(failed(none, rejected, t));
        };
        let grip = hold.grip.clone();
        let firsts = self.first_places(&part, &graph, &grip, &mut rejected);
        drop(hold);
        let tried = firsts.len();
        let (mut search_ms, mut motion_ms) = (0.0, 0.0);
        for (node, m) in firsts {
            if deadline.is_some_and(|d| Instant::now() >= d) {
                let limit_s = self.plan_timeout.map_or(0.0, |d| d.as_secs_f64());
                return Ok(failed(Err(PlanFailure::Timeout { limit_s }), rejected, t));
            }
            // The moves that carry the part there and let go (the hold borrows the cell,
            // so it is made again for each first placement tried; usually one is).
            let moves = Hold::new(&part, &self.cell, &self.cell.world, q, part_world)
                .and_then(|hold| hold.place_at(&node.world, &m));
            let Some(place) = moves else {
                let why = "the carry there, the place or the retreat is blocked";
                rejected.from_hand.push((node, why.to_string()));
                continue;
            };
            let on = (object, scale, &stand_in);
            let timings = (&mut search_ms, &mut motion_ms);
            let Some((plan, motion)) = self.on_from(&part, node, &m, on, timings, &mut rejected)?
            else {
                continue;
            };
            let mut moves = place;
            moves.extend(motion.moves);
            return Ok(PlanReport {
                part: part.clone(),
                plan: Ok(plan),
                motion: Some(Ok(MotionPlan { moves })),
                timings: RequestTimings {
                    precompute_ms,
                    graph_build_ms,
                    search_ms,
                    motion_ms,
                    total_ms: t.elapsed().as_secs_f64() * 1e3,
                },
                rejected,
                from_hand: true,
            });
        }
        let none = Err(PlanFailure::NoPlaceFromHand { tried });
        Ok(failed(none, rejected, t))
    }

    /// The first placements the grip `grip` can put the part into (up to [`FIRST_PLACES`]),
    /// nearest the goal first, each with its feasible moment; the others' moment failures
    /// go to `rejected`.
    fn first_places(
        &self,
        part: &PartPlan,
        graph: &RegraspGraph,
        grip: &Grasp,
        rejected: &mut Rejections,
    ) -> Vec<(Node, Moment)> {
        let hops = graph.hops_to_goal();
        let mut order: Vec<usize> = (0..graph.nodes.len())
            .filter(|&i| i != graph.start && hops[i] != usize::MAX)
            .filter(|&i| {
                let n = &graph.nodes[i];
                part.grasp_set(n.kind, n.placement).contains(grip.id)
            })
            .collect();
        order.sort_by_key(|&i| (hops[i], i));
        let solid = &part.object.solid;
        let mut firsts: Vec<(Node, Moment)> = Vec::new();
        for i in order {
            if firsts.len() == FIRST_PLACES {
                break;
            }
            let node = &graph.nodes[i];
            match moment(&self.cell, &self.cell.world, solid, &node.world, grip) {
                Ok(m) => firsts.push((node.clone(), m)),
                Err(why) => rejected.moments.push((node.clone(), grip.id, why)),
            }
        }
        firsts
    }

    /// The plan on from the first placement `node` (put down there with moment `m`): the
    /// way home when it is the goal, else the usual search from it for `object` at
    /// `scale` (the request `stand_in` with its start there). `None`, with why in
    /// `rejected`, when there is none; the search's and the motion's times are added up.
    fn on_from(
        &mut self,
        part: &Arc<PartPlan>,
        node: Node,
        m: &Moment,
        (object, scale, stand_in): (&str, f64, &PlanRequest),
        (search_ms, motion_ms): (&mut f64, &mut f64),
        rejected: &mut Rejections,
    ) -> Result<Option<(RegraspPlan, MotionPlan)>, ObjectError> {
        if node.role == NodeRole::Goal {
            // Put down at the goal: nothing left but the way home.
            let plan = RegraspPlan {
                path: vec![node.clone()],
                transfers: Vec::new(),
                stats: SearchStats::default(),
            };
            let t_motion = Instant::now();
            let home = generate_motion(&plan, part, &self.cell, &self.cell.world, &m.retreat);
            *motion_ms += t_motion.elapsed().as_secs_f64() * 1e3;
            return Ok(match home {
                Ok(motion) => Some((plan, motion)),
                Err(e) => {
                    let why = format!("no way home from it: {e}");
                    rejected.from_hand.push((node, why));
                    None
                }
            });
        }
        let from_there = PlanRequest {
            start: TablePose::at(&node),
            start_kind: node.kind,
            ..*stand_in
        };
        let with_motion = (true, &m.retreat);
        let banned = super::Banned::default();
        let mut report = self.plan_without(object, scale, &from_there, with_motion, banned)?;
        *search_ms += report.timings.graph_build_ms + report.timings.search_ms;
        *motion_ms += report.timings.motion_ms;
        rejected.moments.append(&mut report.rejected.moments);
        rejected.edges.append(&mut report.rejected.edges);
        rejected.banned.append(&mut report.rejected.banned);
        Ok(match (report.plan, report.motion) {
            (Ok(plan), Some(Ok(motion))) => Some((plan, motion)),
            (plan, motion) => {
                let why = match (plan, motion) {
                    (Err(e), _) => e.to_string(),
                    (_, Some(Err(e))) => e.to_string(),
                    _ => "no motion".to_string(),
                };
                let why = format!("no plan on from there: {why}");
                rejected.from_hand.push((node, why));
                None
            }
        })
    }
}
