//! What the planner's recording is given: the timelines, an event's [`Level`] and the
//! [`PlanView`] of one plan. A leaf of `viz`: [`super::PlanLog`] takes them and
//! [`super::draw`] draws them.

use nalgebra::Isometry3;

use crate::plan::{CellModel, PlanReport, PlanRequest};

/// The planner's plan sequence number in the recording.
pub const PLAN_TIMELINE: &str = "plan";
/// The executor's clock (shared with the executor's logger).
pub const EXECUTOR_TIMELINE: &str = "executor_time";

/// How serious a logged event is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Info,
    Warn,
    Error,
}

/// One plan to draw.
pub struct PlanView<'a> {
    pub arm: &'a str,
    pub request_id: u64,
    /// The arm's executor clock when the plan was made, if known.
    pub executor_time_s: Option<f64>,
    pub request: &'a PlanRequest,
    pub report: &'a PlanReport,
    pub cell: &'a CellModel,
    /// The part where the request starts (world); `None` for a start placement that does
    /// not exist.
    pub part_start: Option<Isometry3<f64>>,
    /// The motion durations (s) of the plans compared with this one and not chosen,
    /// cheapest first (empty when only one was made).
    pub runner_up_s: &'a [f64],
}
