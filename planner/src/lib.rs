//! The regrasp planner of the cell (paper §III, DESIGN §6).
//!
//! - [`geometry`]: exact f64 meshes, faces, hulls and surface samples of parts.
//! - [`collision`]: the one module that speaks parry3d.
//! - [`object`]: the built-in parts and user meshes with their derived geometry.
//! - [`placement`]: planar and pin placements.
//! - [`grasp`]: parallel-jaw grasps of the part alone.
//! - [`graph`]: per-part precomputation and the two-layer regrasp graph.
//! - [`plan`]: one request: search with lazy repair, IK and collision at each moment.
//! - [`motion`]: collision-checked, timed joint motion for a sequence.
//! - [`kinematics`]: IRB140 inverse kinematics within the URDF's limits.
//! - [`service`]: the `cell/plan` service loop streaming segments to the executors.
//! - [`viz`]: what the planner logs to rerun, and `planner inspect`.
//! - [`experiment`]: the paper's experiments: trials over the workspace grid, sweeps, plots.
//! - [`cli`]: what the `planner` subcommands print, callable from tests.

pub mod cell;
pub mod cli;
pub mod collision;
pub mod experiment;
pub mod geometry;
pub mod graph;
pub mod grasp;
pub mod kinematics;
pub mod motion;
pub mod object;
pub mod placement;
pub mod plan;
pub mod service;
pub mod viz;
