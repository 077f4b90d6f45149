//! Everything about a part that does not depend on where it is (paper §III-A): placements,
//! grasps and which grasps each placement leaves usable. Computed once per part and
//! settings, then cached by the planner.

use std::time::Instant;

use cell_config::CellConfig;
use cell_robot::GripperModel;
use nalgebra::Isometry3;

use super::GraspSet;
use crate::collision::hand_clear_of_fixtures;
use crate::geometry::surface_samples;
use crate::grasp::{Grasp, GraspParameters, plan_grasps};
use crate::object::{ObjectError, ObjectModel};
use crate::placement::{
    PhysicsModels, PinParameters, Placement, keep_robust, pin_placements, planar_placements,
};

/// Hand opening beyond the part on each side when approaching (m).
pub const GRASP_CLEARANCE_M: f64 = 0.002;

/// The settings a precomputation depends on (the cache key with the part's name).
#[derive(Debug, Clone, PartialEq)]
pub struct PartSettings {
    pub scale: f64,
    pub grasp: GraspParameters,
    pub pin: PinParameters,
    pub pin_radius_m: f64,
    pub sample_step_m: f64,
    pub edge_margin_m: f64,
    pub stability_margin: f64,
    /// Keep only the pin placements that hold in these physics models.
    pub robust: Option<PhysicsModels>,
}

impl PartSettings {
    /// The settings of a cell file at grasp density `density`.
    pub fn from_config(config: &CellConfig) -> Self {
        let p = &config.planner;
        Self {
            scale: p.object_scale,
            grasp: GraspParameters {
                density: p.grasp_density,
                sample_step_m: p.grasp_sample_step_m,
                edge_margin_m: p.edge_margin_m,
                mu: p.friction_mu,
                clearance_m: GRASP_CLEARANCE_M,
            },
            pin: PinParameters {
                length_m: config.pin.length_m,
                mu: p.friction_mu,
                radius_m: config.pin.radius_m,
                tip: cell_sim::PinTip::of_cell(config),
                choice: crate::placement::LeanChoice::of_cell(config),
            },
            pin_radius_m: config.pin.radius_m,
            sample_step_m: p.sample_step_m,
            edge_margin_m: p.edge_margin_m,
            stability_margin: p.stability_margin,
            robust: p
                .robust_placements
                .then(|| PhysicsModels::of_cell(config, p.friction_mu)),
        }
    }
}

/// Time spent in each precomputation stage (ms).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PrecomputeTimings {
    pub object_ms: f64,
    pub placements_ms: f64,
    pub grasps_ms: f64,
    pub placement_grasps_ms: f64,
}

/// A part's placements and grasps, with each placement's usable grasps.
pub struct PartPlan {
    pub object: ObjectModel,
    pub settings: PartSettings,
    pub grasps: Vec<Grasp>,
    pub planar: Vec<Placement>,
    pub pin: Vec<Placement>,
    /// Grasps whose hand stays clear of the table (and pin) in each planar placement.
    pub planar_grasps: Vec<GraspSet>,
    pub pin_grasps: Vec<GraspSet>,
    pub timings: PrecomputeTimings,
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

impl PartPlan {
    /// Loads `object` and computes its placements and grasps.
    pub fn compute(
        object: &str,
        settings: &PartSettings,
        gripper: &GripperModel,
    ) -> Result<Self, ObjectError> {
        let t = Instant::now();
        let model = ObjectModel::load(object, settings.scale)?;
        let object_ms = ms(t);

        let t = Instant::now();
        let planar = planar_placements(&model, settings.stability_margin);
        let samples = surface_samples(
            &model.mesh,
            &model.faces,
            settings.sample_step_m,
            settings.edge_margin_m,
        );
        let mut pin = pin_placements(&model, &samples, &settings.pin);
        if let Some(models) = &settings.robust {
            let shape = cell_sim::PartShape::load(object, settings.scale).map_err(|e| {
                ObjectError::Read {
                    path: object.to_string(),
                    detail: format!("cannot put it in the physics world: {e}"),
                }
            })?;
            pin = keep_robust(models, &shape, pin, settings.pin.length_m);
        }
        let placements_ms = ms(t);

        let t = Instant::now();
        let grasps = plan_grasps(&model, gripper, &settings.grasp);
        let grasps_ms = ms(t);

        let t = Instant::now();
        let usable = |placements: &[Placement], with_pin: bool| -> Vec<GraspSet> {
            placements
                .iter()
                .map(|p| {
                    let mut set = GraspSet::with_capacity(grasps.len());
                    for g in &grasps {
                        let flange = p.pose * g.flange_in_object(gripper);
                        let pin =
                            with_pin.then_some((settings.pin.length_m, settings.pin_radius_m));
                        if hand_clear_of_fixtures(
                            gripper,
                            &flange,
                            g.width_m + 2.0 * GRASP_CLEARANCE_M,
                            pin,
                        ) {
                            set.insert(g.id);
                        }
                    }
                    set
                })
                .collect()
        };
        let planar_grasps = usable(&planar, false);
        let pin_grasps = usable(&pin, true);
        let placement_grasps_ms = ms(t);

        Ok(Self {
            object: model,
            settings: settings.clone(),
            grasps,
            planar,
            pin,
            planar_grasps,
            pin_grasps,
            timings: PrecomputeTimings {
                object_ms,
                placements_ms,
                grasps_ms,
                placement_grasps_ms,
            },
        })
    }

    /// Total precomputation time (ms).
    pub fn total_ms(&self) -> f64 {
        let t = &self.timings;
        t.object_ms + t.placements_ms + t.grasps_ms + t.placement_grasps_ms
    }

    /// The planar placement the part at `world` is nearest to resting in, on a table at
    /// height `surface_z`: the one whose table frame there is closest to upright, with the
    /// (x, y, yaw) that frame has and how far it is from lying flat on the table.
    /// `None` for a part with no planar placements.
    pub fn nearest_planar(&self, world: &Isometry3<f64>, surface_z: f64) -> Option<RestFit> {
        Self::nearest_of(&self.planar, world, surface_z, None)
    }

    /// [`Self::nearest_planar`] among the part's pin placements, for a pin at `pin_xy`: the
    /// fit also says how far the placement's frame is from the pin's axis.
    pub fn nearest_pin(
        &self,
        world: &Isometry3<f64>,
        surface_z: f64,
        pin_xy: [f64; 2],
    ) -> Option<RestFit> {
        Self::nearest_of(&self.pin, world, surface_z, Some(pin_xy))
    }

    fn nearest_of(
        placements: &[Placement],
        world: &Isometry3<f64>,
        surface_z: f64,
        pin_xy: Option<[f64; 2]>,
    ) -> Option<RestFit> {
        placements
            .iter()
            .map(|p| {
                let spot = world * p.pose.inverse();
                let up = spot.rotation * nalgebra::Vector3::z();
                let forward = spot.rotation * nalgebra::Vector3::x();
                let (x, y) = (spot.translation.x, spot.translation.y);
                RestFit {
                    placement: p.id,
                    x_m: x,
                    y_m: y,
                    yaw_rad: forward.y.atan2(forward.x),
                    tilt_rad: up.z.clamp(-1.0, 1.0).acos(),
                    height_error_m: spot.translation.z - surface_z,
                    pin_offset_m: pin_xy.map_or(0.0, |[px, py]| (x - px).hypot(y - py)),
                }
            })
            .min_by(|a, b| {
                let misfit = |f: &RestFit| f.tilt_rad + 10.0 * f.pin_offset_m;
                misfit(a).total_cmp(&misfit(b))
            })
    }

    /// The world pose of the part resting in placement `p` at (x, y) with `yaw` about the
    /// vertical, on a table at height `surface_z`.
    pub fn world_pose(p: &Placement, x: f64, y: f64, yaw: f64, surface_z: f64) -> Isometry3<f64> {
        let spot = Isometry3::new(
            nalgebra::Vector3::new(x, y, surface_z),
            nalgebra::Vector3::z() * yaw,
        );
        spot * p.pose
    }
}

/// How a part's measured pose fits one of its planar or pin placements
/// ([`PartPlan::nearest_planar`], [`PartPlan::nearest_pin`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestFit {
    /// Index into the part's planar (or pin) placements.
    pub placement: usize,
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
    /// Angle between the placement's table normal and the vertical (rad).
    pub tilt_rad: f64,
    /// Height of the placement's table frame above the table surface (m).
    pub height_error_m: f64,
    /// For a pin placement, how far its frame is from the pin's axis (m); 0 for planar.
    pub pin_offset_m: f64,
}
