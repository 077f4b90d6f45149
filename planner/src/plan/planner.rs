//! The planning API the `planner` process serves: parts cached per name and settings,
//! one call per request from table poses to timed motion.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

use cell_config::{ArmConfig, CellConfig};
use cell_robot::RobotModel;

use super::{
    Banned, CellModel, MomentFailure, NodeKey, PlanFailure, PlanRequest, RegraspPlan, Search,
    plan_sequence,
};
use crate::graph::Node;

/// How many blocked transfers a request may ban before its motion failure is reported.
pub const MOTION_RETRIES: usize = 8;
use crate::graph::{PartPlan, PartSettings};
use crate::motion::{MotionFailure, MotionPlan, generate_motion};
use crate::object::ObjectError;

/// Time spent per stage of one request (ms).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RequestTimings {
    /// Zero when the part came from the cache.
    pub precompute_ms: f64,
    pub graph_build_ms: f64,
    pub search_ms: f64,
    pub motion_ms: f64,
    pub total_ms: f64,
}

/// What became of one request.
pub struct PlanReport {
    pub part: Arc<PartPlan>,
    pub plan: Result<RegraspPlan, PlanFailure>,
    /// `None` when motion was not asked for or no sequence was found.
    pub motion: Option<Result<MotionPlan, MotionFailure>>,
    pub timings: RequestTimings,
    /// What the search tried and dropped on the way.
    pub rejected: Rejections,
    /// The plan begins with a place: the part was in the hand ([`RequestPlanner::plan_held`]),
    /// and `plan.path[0]` is where the hand puts it first.
    pub from_hand: bool,
}

/// The candidates a request's searches tried and dropped, with why, in the order they
/// were dropped.
#[derive(Debug, Clone, Default)]
pub struct Rejections {
    /// A grasp (by id) whose pick-up or put-down moment at a node failed.
    pub moments: Vec<(Node, usize, MomentFailure)>,
    /// A transfer between two nodes no shared grasp could make: its edge was removed.
    pub edges: Vec<(Node, Node)>,
    /// A transfer (with its grasp) the motion stage could not connect: banned, and the
    /// search run again.
    pub banned: Vec<(Node, Node, usize, MotionFailure)>,
    /// A placement the held part's grip reaches but the hand could not carry it to, or
    /// from which no plan led on to the goal (with why).
    pub from_hand: Vec<(Node, String)>,
}

impl Rejections {
    pub fn len(&self) -> usize {
        self.moments.len() + self.edges.len() + self.banned.len() + self.from_hand.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// One line per candidate: first placements from the hand that failed, banned
    /// transfers (they cost a search each), removed transfers, then failed moments.
    pub fn lines(&self) -> Vec<String> {
        let banned = self.banned.iter().map(|(a, b, g, why)| {
            format!(
                "banned transfer {} → {} with grasp {g}: its motion failed ({why}); searched again without it",
                node_text(a),
                node_text(b)
            )
        });
        let edges = self.edges.iter().map(|(a, b)| {
            format!(
                "removed transfer {} → {}: no shared grasp passes at both ends",
                node_text(a),
                node_text(b)
            )
        });
        let moments = self.moments.iter().map(|(n, g, why)| {
            let why = match why {
                MomentFailure::Unreachable(at) => {
                    format!("no IK solution within the joint limits for the {at} pose")
                }
                MomentFailure::Collision(at, hit) => format!("collision at the {at} pose: {hit:?}"),
                MomentFailure::Line(at, line) => {
                    format!("the straight {at} line is impossible: {line:?}")
                }
            };
            format!("grasp {g} at {}: {why}", node_text(n))
        });
        let from_hand = self
            .from_hand
            .iter()
            .map(|(n, why)| format!("from the hand to {}: {why}", node_text(n)));
        from_hand
            .chain(banned)
            .chain(edges)
            .chain(moments)
            .collect()
    }
}

/// "pin placement 3 at (0.45, -0.10) 30°", with the node's role when it is an end.
fn node_text(n: &Node) -> String {
    let kind = match n.kind {
        crate::placement::PlacementKind::Planar => "planar",
        crate::placement::PlacementKind::Pin => "pin",
    };
    let role = match n.role {
        crate::graph::NodeRole::Start => "start, ",
        crate::graph::NodeRole::Goal => "goal, ",
        crate::graph::NodeRole::Intermediate => "",
    };
    format!(
        "{role}{kind} placement {} at ({:.2}, {:.2}) {:.0}°",
        n.placement,
        n.spot[0],
        n.spot[1],
        n.spot[2].to_degrees()
    )
}

impl PlanReport {
    /// Whether the request can be executed (a sequence and, if asked, its motion).
    pub fn success(&self) -> bool {
        self.plan.is_ok() && self.motion.as_ref().is_none_or(|m| m.is_ok())
    }

    /// Machine-readable reason of a failure.
    pub fn reason_code(&self) -> Option<&'static str> {
        match (&self.plan, &self.motion) {
            (Err(e), _) => Some(e.code()),
            (Ok(_), Some(Err(MotionFailure::Blocked { .. } | MotionFailure::Injected { .. }))) => {
                Some("motion_blocked")
            }
            (Ok(_), Some(Err(MotionFailure::Line { .. }))) => Some("no_straight_line"),
            _ => None,
        }
    }

    /// Human-readable reason of a failure.
    pub fn reason(&self) -> Option<String> {
        match (&self.plan, &self.motion) {
            (Err(e), _) => Some(e.to_string()),
            (Ok(_), Some(Err(e))) => Some(e.to_string()),
            _ => None,
        }
    }
}

/// Plans requests for one arm, caching each part's precomputation.
pub struct RequestPlanner {
    /// Shared with whoever draws this arm's plans (the service loop).
    pub cell: Arc<CellModel>,
    settings: PartSettings,
    cache: HashMap<(String, u64), Arc<PartPlan>>,
    /// Bound on one request's planning (`planner.plan_timeout_s` when serving), checked
    /// before each moment check of the search and between the stages; a part's first
    /// precomputation and a motion stage under way finish first.
    pub plan_timeout: Option<std::time::Duration>,
}

impl RequestPlanner {
    pub fn new(config: &CellConfig, robot: RobotModel, arm: &ArmConfig) -> Self {
        Self {
            cell: Arc::new(CellModel::new(config, robot, arm)),
            settings: PartSettings::from_config(config),
            cache: HashMap::new(),
            plan_timeout: None,
        }
    }

    /// This planner with each request's planning bounded by `limit`.
    pub fn with_timeout(self, limit: std::time::Duration) -> Self {
        Self {
            plan_timeout: Some(limit),
            ..self
        }
    }

    /// The precomputed part (from the cache when seen before), and the ms it took.
    pub fn part(&mut self, object: &str, scale: f64) -> Result<(Arc<PartPlan>, f64), ObjectError> {
        let key = (object.to_string(), scale.to_bits());
        if let Some(part) = self.cache.get(&key) {
            return Ok((part.clone(), 0.0));
        }
        let t = Instant::now();
        let settings = PartSettings {
            scale,
            ..self.settings.clone()
        };
        let part = Arc::new(PartPlan::compute(object, &settings, &self.cell.gripper)?);
        self.cache.insert(key, part.clone());
        Ok((part, t.elapsed().as_secs_f64() * 1e3))
    }

    /// Plans one request; with `with_motion`, also its timed joint motion from home. A
    /// transfer whose joint moves are blocked is banned and the search repeated, up to
    /// `MOTION_RETRIES` times.
    pub fn plan(
        &mut self,
        object: &str,
        scale: f64,
        request: &PlanRequest,
        with_motion: bool,
    ) -> Result<PlanReport, ObjectError> {
        let home = self.cell.home;
        self.plan_from(object, scale, request, with_motion, &home)
    }

    /// [`Self::plan`] with the motion starting (and ending) at `start` instead of home.
    pub fn plan_from(
        &mut self,
        object: &str,
        scale: f64,
        request: &PlanRequest,
        with_motion: bool,
        start: &crate::kinematics::Joints,
    ) -> Result<PlanReport, ObjectError> {
        self.plan_without(
            object,
            scale,
            request,
            (with_motion, start),
            Banned::default(),
        )
    }

    /// Up to `k` distinct plans of one request with their motion from home, cheapest to
    /// execute first: by the motion's duration, fewer placements breaking a tie; each with
    /// the order it was found in (0: [`Self::plan`]'s). Each next search also bans the
    /// first transfer (its edge and grasp) of every plan found so far, so each alternative
    /// starts another way. When the first search finds nothing, its report (with the
    /// reason) is the only one.
    pub fn alternatives(
        &mut self,
        object: &str,
        scale: f64,
        request: &PlanRequest,
        k: usize,
    ) -> Result<Vec<(usize, PlanReport)>, ObjectError> {
        let home = self.cell.home;
        self.alternatives_from(object, scale, request, (true, &home), k)
    }

    /// What executing `report` costs (s), and whether that is the planned motion's
    /// duration (true) or, without motion, a lower bound from the joint distances between
    /// its moments: every move takes at least its largest joint travel over that joint's
    /// speed limit (from `start`, through each transfer's six poses, and home). `None`
    /// without a sequence.
    pub fn cost_s(
        &self,
        report: &PlanReport,
        start: &crate::kinematics::Joints,
    ) -> Option<(f64, bool)> {
        if let Some(Ok(motion)) = &report.motion {
            return Some((motion.duration_s(), true));
        }
        let plan = report.plan.as_ref().ok()?;
        let speed = self.cell.robot.velocity_limits();
        let mut poses = vec![*start];
        for t in &plan.transfers {
            let (a, b) = (&t.pick, &t.place);
            poses.extend([a.retreat, a.grasp, a.lift, b.lift, b.grasp, b.retreat]);
        }
        poses.push(self.cell.home);
        let bound = crate::motion::timing::least_times(&poses, &speed)
            .iter()
            .sum();
        Some((bound, false))
    }

    /// [`Self::alternatives`] with the motion starting at `start` instead of home (what the
    /// planner service runs with `planner.alternatives`), and with `with_motion` false
    /// the sequences only, ranked by [`Self::cost_s`]'s bound.
    pub fn alternatives_from(
        &mut self,
        object: &str,
        scale: f64,
        request: &PlanRequest,
        (with_motion, start): (bool, &crate::kinematics::Joints),
        k: usize,
    ) -> Result<Vec<(usize, PlanReport)>, ObjectError> {
        let mut banned = Banned::default();
        let mut found: Vec<(usize, PlanReport)> = Vec::new();
        // One bound for all the searches: the later ones get what the earlier left, and
        // a search cut short by it ends the comparison with the plans found so far.
        let (began, limit) = (Instant::now(), self.plan_timeout);
        while found.len() < k.max(1) {
            if let Some(limit) = limit {
                let left = limit.saturating_sub(began.elapsed());
                if left.is_zero() && !found.is_empty() {
                    break;
                }
                self.plan_timeout = Some(if found.is_empty() { limit } else { left });
            }
            let report =
                self.plan_without(object, scale, request, (with_motion, start), banned.clone());
            self.plan_timeout = limit;
            let report = report?;
            let first = match &report.plan {
                Ok(plan) if report.success() => (
                    NodeKey::of(&plan.path[0]),
                    NodeKey::of(&plan.path[1]),
                    plan.transfers[0].grasp,
                ),
                _ if found.is_empty() => return Ok(vec![(0, report)]),
                _ => break,
            };
            banned.insert(first);
            found.push((found.len(), report));
        }
        let key = |r: &PlanReport| {
            let cost = self.cost_s(r, start).map_or(f64::INFINITY, |(c, _)| c);
            let placements = r.plan.as_ref().map_or(usize::MAX, |p| p.path.len());
            (cost, placements)
        };
        let mut keyed: Vec<((f64, usize), (usize, PlanReport))> =
            found.into_iter().map(|f| (key(&f.1), f)).collect();
        keyed.sort_by(|((ca, pa), _), ((cb, pb), _)| ca.total_cmp(cb).then(pa.cmp(pb)));
        Ok(keyed.into_iter().map(|(_, f)| f).collect())
    }

    /// [`Self::plan_from`] (`motion`: whether to plan it, and from where) with the
    /// transfers of `banned` never used.
    pub(super) fn plan_without(
        &mut self,
        object: &str,
        scale: f64,
        request: &PlanRequest,
        (with_motion, start): (bool, &crate::kinematics::Joints),
        banned: Banned,
    ) -> Result<PlanReport, ObjectError> {
        let t = Instant::now();
        let deadline = self.plan_timeout.map(|limit| t + limit);
        let late = || deadline.is_some_and(|d| Instant::now() >= d);
        let timeout = PlanFailure::Timeout {
            limit_s: self.plan_timeout.map_or(0.0, |d| d.as_secs_f64()),
        };
        let (part, precompute_ms) = self.part(object, scale)?;
        let mut search = Search {
            deadline,
            banned,
            ..Search::default()
        };
        let (mut graph_build_ms, mut search_ms, mut motion_ms) = (0.0, 0.0, 0.0);
        let mut motion_bans = Vec::new();
        loop {
            let mut plan = match late() {
                true => Err(timeout.clone()),
                false => plan_sequence(&part, &self.cell, &self.cell.world, request, &mut search),
            };
            // The search's timeout carries no bound; this request's is `timeout`.
            if matches!(plan, Err(PlanFailure::Timeout { .. })) {
                plan = Err(timeout.clone());
            }
            if let Ok(p) = &plan {
                graph_build_ms += p.stats.build_ms;
                search_ms += p.stats.search_ms;
            }
            if plan.is_ok() && with_motion && late() {
                plan = Err(timeout.clone());
            }
            let t_motion = Instant::now();
            let motion = match (&plan, with_motion) {
                (Ok(p), true) => Some(generate_motion(
                    p,
                    &part,
                    &self.cell,
                    &self.cell.world,
                    start,
                )),
                _ => None,
            };
            motion_ms += if motion.is_some() {
                t_motion.elapsed().as_secs_f64() * 1e3
            } else {
                0.0
            };
            let retry = match (&plan, &motion) {
                (Ok(p), Some(Err(failure)))
                    if failure.transfer() < p.transfers.len()
                        && motion_bans.len() < MOTION_RETRIES =>
                {
                    let k = failure.transfer();
                    motion_bans.push((
                        p.path[k].clone(),
                        p.path[k + 1].clone(),
                        p.transfers[k].grasp,
                        failure.clone(),
                    ));
                    search.banned.insert((
                        NodeKey::of(&p.path[k]),
                        NodeKey::of(&p.path[k + 1]),
                        p.transfers[k].grasp,
                    ))
                }
                _ => false,
            };
            if !retry {
                let timings = RequestTimings {
                    precompute_ms,
                    graph_build_ms,
                    search_ms,
                    motion_ms,
                    total_ms: t.elapsed().as_secs_f64() * 1e3,
                };
                let rejected = Rejections {
                    moments: std::mem::take(&mut search.failed_moments),
                    edges: std::mem::take(&mut search.removed),
                    banned: motion_bans,
                    from_hand: Vec::new(),
                };
                return Ok(PlanReport {
                    part,
                    plan,
                    motion,
                    timings,
                    rejected,
                    from_hand: false,
                });
            }
        }
    }
}
