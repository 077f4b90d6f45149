//! The figures of a run's trials: per setting (the success rate and regrasp length of the
//! paper's tables) and per grid corner (its spatial maps).

use super::spec::{GridPoint, Trial};
use crate::plan::SupportMode;

/// Success rate and lengths of one (object, value, support).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub object: String,
    pub value: Option<f64>,
    pub support: SupportMode,
    pub trials: usize,
    pub successes: usize,
    /// Failures by reason code, in a fixed order.
    pub failures: Vec<(&'static str, usize)>,
    /// Mean intermediate placements over the successful trials.
    pub mean_regrasps: Option<f64>,
    pub mean_build_ms: f64,
    pub mean_search_ms: f64,
    pub p95_plan_ms: f64,
    pub mean_nodes: f64,
    pub mean_edges: f64,
}

impl Summary {
    pub fn success_rate(&self) -> f64 {
        self.successes as f64 / self.trials.max(1) as f64
    }
}

/// The failure codes a trial can end with, in the order the summaries list them.
pub const FAILURE_CODES: [&str; 5] = [
    "start_unreachable",
    "goal_unreachable",
    "no_common_grasp",
    "graph_disconnected",
    "invalid_request",
];

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// Groups the trials by (object, value, support), in the order they first appear.
pub fn summarize(trials: &[Trial]) -> Vec<Summary> {
    let mut keys: Vec<(&str, Option<f64>, SupportMode)> = Vec::new();
    for t in trials {
        let key = (t.object.as_str(), t.value, t.support);
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    keys.into_iter()
        .map(|(object, value, support)| {
            let group: Vec<&Trial> = trials
                .iter()
                .filter(|t| t.object == object && t.value == value && t.support == support)
                .collect();
            let mut plan_ms: Vec<f64> = group.iter().map(|t| t.build_ms + t.search_ms).collect();
            plan_ms.sort_by(f64::total_cmp);
            let p95 = plan_ms
                .get(((plan_ms.len() as f64 * 0.95).ceil() as usize).saturating_sub(1))
                .copied()
                .unwrap_or(0.0);
            Summary {
                object: object.to_string(),
                value,
                support,
                trials: group.len(),
                successes: group.iter().filter(|t| t.success).count(),
                failures: FAILURE_CODES
                    .iter()
                    .map(|&code| {
                        let n = group.iter().filter(|t| t.reason == Some(code)).count();
                        (code, n)
                    })
                    .collect(),
                mean_regrasps: mean(group.iter().filter_map(|t| t.regrasps.map(|r| r as f64))),
                mean_build_ms: mean(group.iter().map(|t| t.build_ms)).unwrap_or(0.0),
                mean_search_ms: mean(group.iter().map(|t| t.search_ms)).unwrap_or(0.0),
                p95_plan_ms: p95,
                mean_nodes: mean(group.iter().map(|t| t.graph_nodes as f64)).unwrap_or(0.0),
                mean_edges: mean(group.iter().map(|t| t.graph_edges as f64)).unwrap_or(0.0),
            }
        })
        .collect()
}

/// Success rate and mean length at one grid corner for one (object, value, support).
#[derive(Debug, Clone, PartialEq)]
pub struct GridCell {
    pub object: String,
    pub value: Option<f64>,
    pub support: SupportMode,
    pub point: GridPoint,
    pub trials: usize,
    pub successes: usize,
    pub mean_regrasps: Option<f64>,
}

/// Per-corner figures (the paper's spatial maps), in trial order.
pub fn grid_cells(trials: &[Trial]) -> Vec<GridCell> {
    let mut cells: Vec<GridCell> = Vec::new();
    let mut regrasp_sums: Vec<usize> = Vec::new();
    let mut index = std::collections::HashMap::new();
    for t in trials {
        let key = (
            t.object.as_str(),
            t.value.map(f64::to_bits),
            t.support.name(),
            t.point.ix,
            t.point.iy,
        );
        let k = *index.entry(key).or_insert_with(|| {
            cells.push(GridCell {
                object: t.object.clone(),
                value: t.value,
                support: t.support,
                point: t.point,
                trials: 0,
                successes: 0,
                mean_regrasps: None,
            });
            regrasp_sums.push(0);
            cells.len() - 1
        });
        cells[k].trials += 1;
        if let Some(r) = t.regrasps {
            cells[k].successes += 1;
            regrasp_sums[k] += r;
        }
    }
    for (c, sum) in cells.iter_mut().zip(regrasp_sums) {
        c.mean_regrasps = (c.successes > 0).then(|| sum as f64 / c.successes as f64);
    }
    cells
}
