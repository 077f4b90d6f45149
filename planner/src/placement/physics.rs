//! The planner's placements tested in a physics world instead of trusted (DESIGN §11):
//! each placement is set in a rapier world and watched, under the planner's own model (the
//! cell's pin, a frictionless table, the planner's μ) and under the cell's (its frictions).
//!
//! - [`check_placement`]: the drift of a placement as placed, under both models.
//! - [`holds_when_disturbed`]: still at rest near its pose when displaced by 1 mm and
//!   tilted by 1° each way.
//! - [`keep_robust`]: the placements stable as placed under both models and holding when
//!   disturbed under the model `[planner] robust_model` names (the cell's frictions by
//!   default): what the planner keeps of its pin placements (`[planner]
//!   robust_placements`). A real release is never exact to a millimetre.
//!
//! The verdicts are kept on disk ([`super::verdict_cache`]): a planner meeting a part
//! again reads them instead of stepping the worlds.
//!
//! The world is the placement's table frame: the table plane at z = 0 and, for pin
//! placements, the pin standing at the origin.

use cell_config::CellConfig;
use cell_sim::{
    CHECK_DURATION_S, Drift, PartShape, STABLE_DEG, STABLE_MM, Scene, WorldSettings,
    placement_drift,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::{Placement, PlacementKind, verdict_cache};

/// Solver substeps per 1 ms step for resting checks: enough for a lean to hold still
/// within 0.005 mm when it is stable.
const CHECK_SUBSTEPS: u32 = 4;

/// The disturbances of the robustness check: displacement (m) and tilt (rad).
const NUDGE_M: f64 = 0.001;
const TILT_RAD: f64 = std::f64::consts::PI / 180.0;

/// How long a disturbed placement is watched (s): an unstable lean moves ≥ 0.6 mm within
/// 0.5 s.
const DISTURBED_WATCH_S: f64 = 1.5;

/// The two contact models a placement is checked under, and the pin's radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicsModels {
    pub planner: WorldSettings,
    pub cell: WorldSettings,
    pub pin_radius_m: f64,
    /// The model robust placements must hold disturbed under (one of the two).
    pub disturbed: WorldSettings,
}

impl PhysicsModels {
    /// The models of a cell file, the planner's with friction coefficient `mu` at the pin.
    pub fn of_cell(config: &CellConfig, mu: f64) -> Self {
        let resting = |settings: WorldSettings| WorldSettings {
            dt_s: 1e-3,
            substeps: CHECK_SUBSTEPS,
            ..settings
        };
        let mut planner = WorldSettings::planner_model(config);
        planner.friction.pin = mu;
        planner.friction.part = mu;
        let (planner, cell) = (resting(planner), resting(WorldSettings::cell(config)));
        Self {
            planner,
            cell,
            pin_radius_m: config.pin.radius_m,
            disturbed: if config.planner.robust_model == "planner" {
                planner
            } else {
                cell
            },
        }
    }
}

/// A placement's drift under both models.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicsCheck {
    pub planner_model: Drift,
    pub cell: Drift,
}

/// The table-frame scene of a placement: the pin at the origin for pin placements.
fn scene(models: &PhysicsModels, kind: PlacementKind, pin_length_m: f64) -> Scene {
    Scene {
        table_z_m: 0.0,
        table_x_m: [-0.5, 0.5],
        table_y_m: [-0.5, 0.5],
        table_thickness_m: 0.04,
        pin: (kind == PlacementKind::Pin).then_some((
            [0.0, 0.0],
            pin_length_m,
            models.pin_radius_m,
        )),
    }
}

/// Sets `placement` of `shape` in a world under each model and reports the drift.
pub fn check_placement(
    models: &PhysicsModels,
    shape: &PartShape,
    placement: &Placement,
    pin_length_m: f64,
) -> PhysicsCheck {
    let scene = scene(models, placement.kind, pin_length_m);
    let drift =
        |settings| placement_drift(&scene, settings, shape, &placement.pose, CHECK_DURATION_S);
    PhysicsCheck {
        planner_model: drift(models.planner),
        cell: drift(models.cell),
    }
}

/// Disturbed each way (1 mm along ±x and ±y, 1° about ±x and ±y through the centre of
/// mass) under `settings` (one of `models`), the part comes to rest within the disturbance plus
/// the stability bound of where it started.
pub fn holds_when_disturbed(
    settings: WorldSettings,
    models: &PhysicsModels,
    shape: &PartShape,
    placement: &Placement,
    pin_length_m: f64,
) -> bool {
    let scene = scene(models, placement.kind, pin_length_m);
    let com = placement.com.coords;
    let about_com = |rotation: UnitQuaternion<f64>| {
        Translation3::from(com) * rotation * Translation3::from(-com)
    };
    let disturbances = [
        Isometry3::translation(NUDGE_M, 0.0, 0.0),
        Isometry3::translation(-NUDGE_M, 0.0, 0.0),
        Isometry3::translation(0.0, NUDGE_M, 0.0),
        Isometry3::translation(0.0, -NUDGE_M, 0.0),
        about_com(UnitQuaternion::from_axis_angle(
            &Vector3::x_axis(),
            TILT_RAD,
        )),
        about_com(UnitQuaternion::from_axis_angle(
            &Vector3::x_axis(),
            -TILT_RAD,
        )),
        about_com(UnitQuaternion::from_axis_angle(
            &Vector3::y_axis(),
            TILT_RAD,
        )),
        about_com(UnitQuaternion::from_axis_angle(
            &Vector3::y_axis(),
            -TILT_RAD,
        )),
    ];
    disturbances.iter().all(|nudge| {
        let start = nudge * placement.pose;
        let moved = placement_drift(&scene, settings, shape, &start, DISTURBED_WATCH_S);
        // From the disturbed start; the start itself is 1 mm or 1° off the placement.
        moved.drift_mm < STABLE_MM + NUDGE_M * 1e3 && moved.drift_deg < STABLE_DEG + 1.0
    })
}

/// The ones of `placements` stable as placed under both models and holding when disturbed
/// under `models.disturbed`, renumbered in order.
pub fn keep_robust(
    models: &PhysicsModels,
    shape: &PartShape,
    placements: Vec<Placement>,
    pin_length_m: f64,
) -> Vec<Placement> {
    use rayon::prelude::*;
    let poses: Vec<_> = placements.iter().map(|p| (p.kind, p.pose, p.com)).collect();
    let key = verdict_cache::key(&[
        models,
        &pin_length_m,
        &shape.pieces,
        &poses,
        &(CHECK_SUBSTEPS, NUDGE_M, TILT_RAD, DISTURBED_WATCH_S),
        &(CHECK_DURATION_S, STABLE_MM, STABLE_DEG),
    ]);
    let cache = verdict_cache::folder();
    if let Some(keep) = cache
        .as_deref()
        .and_then(|dir| verdict_cache::load(dir, &key, placements.len()))
    {
        return kept(placements, &keep);
    }
    let keep: Vec<bool> = placements
        .par_iter()
        .map(|p| {
            let check = check_placement(models, shape, p, pin_length_m);
            check.planner_model.stable
                && check.cell.stable
                && holds_when_disturbed(models.disturbed, models, shape, p, pin_length_m)
        })
        .collect();
    if let Some(dir) = &cache {
        verdict_cache::store(dir, &key, &keep);
    }
    kept(placements, &keep)
}

/// The placements whose verdict is true, renumbered in order.
fn kept(placements: Vec<Placement>, keep: &[bool]) -> Vec<Placement> {
    placements
        .into_iter()
        .zip(keep)
        .filter(|(_, keep)| **keep)
        .enumerate()
        .map(|(id, (p, _))| Placement { id, ..p })
        .collect()
}
