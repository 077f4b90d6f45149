//! What a regrasp search finds: the path of placements and, between each two, the grasp
//! and the arm's joints at pick-up and put-down. Plain data: the search that fills it
//! (`crate::plan`) and the motion generated from it (`crate::motion`) both read it here.

use super::Node;
use crate::kinematics::Joints;

/// Joint configurations of one moment and the straight lines between them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moment {
    /// Hand backed off along its approach axis, open, part resting.
    pub retreat: Joints,
    /// Hand at the grasp.
    pub grasp: Joints,
    /// Hand lifted with the part held.
    pub lift: Joints,
}

/// One pick-and-place: transfer k picks the part at `path[k]` with `grasp` and puts it down
/// at `path[k + 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Transfer {
    pub grasp: usize,
    pub pick: Moment,
    pub place: Moment,
}

/// Counters of one search.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SearchStats {
    pub nodes: usize,
    pub edges: usize,
    pub searches: usize,
    pub removed_edges: usize,
    pub moments_checked: usize,
    pub build_ms: f64,
    pub search_ms: f64,
}

/// A found sequence: the graph's nodes on the path and the transfers between them.
#[derive(Debug, Clone)]
pub struct RegraspPlan {
    pub path: Vec<Node>,
    pub transfers: Vec<Transfer>,
    pub stats: SearchStats,
}

impl RegraspPlan {
    /// Intermediate placements used.
    pub fn regrasps(&self) -> usize {
        self.path.len().saturating_sub(2)
    }
}
