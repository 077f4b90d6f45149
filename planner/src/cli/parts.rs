//! `planner placements`, `planner grasps` and `planner export-mesh`.

use std::path::Path;

use anyhow::{Context, bail};
use cell_config::CellConfig;
use cell_robot::GripperModel;
use nalgebra::{Point3, UnitQuaternion, Vector3};
use serde_json::{Value, json};

use super::progress::slow;
use crate::geometry::surface_samples;
use crate::grasp::{GraspParameters, plan_grasps};
use crate::object::{ObjectModel, mesh_file};
use crate::placement::{
    PhysicsCheck, PhysicsModels, PinParameters, Placement, check_placement, holds_when_disturbed,
    keep_robust, pin_placements, planar_placements,
};

/// Which placements `planner placements` lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SupportArg {
    Planar,
    Pin,
}

fn check_range(flag: &str, value: f64, lo: f64, hi: f64, unit: &str) -> anyhow::Result<()> {
    if !(value.is_finite() && value > lo && value <= hi) {
        bail!("{flag} {value} is outside ({lo}, {hi}] {unit}");
    }
    Ok(())
}

fn point(p: &Point3<f64>) -> Value {
    json!([p.x, p.y, p.z])
}

fn vector(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

fn quaternion(q: &UnitQuaternion<f64>) -> Value {
    let q = q.quaternion();
    json!([q.i, q.j, q.k, q.w])
}

fn drift_json(d: &cell_sim::Drift) -> Value {
    json!({ "drift_mm": d.drift_mm, "drift_deg": d.drift_deg, "stable": d.stable })
}

fn placement_json(p: &Placement, physics: Option<&(PhysicsCheck, [bool; 2])>) -> Value {
    let mut value = json!({
        "id": p.id,
        "kind": p.kind.name(),
        "rotation_xyzw": quaternion(&p.pose.rotation),
        "translation_m": vector(&p.pose.translation.vector),
        "com_m": point(&p.com),
        "contacts_m": p.contacts.iter().map(point).collect::<Vec<_>>(),
        "pin_base_m": p.pin.map(|(base, _)| point(&base)),
        "pin_tip_m": p.pin.map(|(_, tip)| point(&tip)),
        "stability_margin": p.stability_margin,
    });
    if let Some((check, disturbed)) = physics {
        value["physics"] = json!({
            "planner_model": drift_json(&check.planner_model),
            "cell": drift_json(&check.cell),
            "holds_when_disturbed": {"planner_model": disturbed[0], "cell": disturbed[1]},
        });
    }
    value
}

/// Options of `planner placements`.
pub struct PlacementsCommand<'a> {
    pub object: &'a str,
    pub scale: Option<f64>,
    pub support: SupportArg,
    pub pin_length_m: Option<f64>,
    pub mu: Option<f64>,
    /// Set each placement in a physics world and report its drift.
    pub physics: bool,
    pub json: bool,
}

/// `planner placements`: the object's planar or pin placements.
pub fn placements(config: &CellConfig, command: &PlacementsCommand) -> anyhow::Result<String> {
    let scale = command.scale.unwrap_or(config.planner.object_scale);
    let pin_length = command.pin_length_m.unwrap_or(config.pin.length_m);
    let mu = command.mu.unwrap_or(config.planner.friction_mu);
    check_range(
        "--pin-length",
        pin_length,
        0.0,
        cell_config::PIN_LENGTH_MAX_M,
        "m",
    )?;
    check_range("--mu", mu, 0.0, 2.0, "")?;
    let object = slow(&format!("loading {}", command.object), || {
        ObjectModel::load(command.object, scale)
    })?;
    let list = slow("computing placements", || match command.support {
        SupportArg::Planar => planar_placements(&object, config.planner.stability_margin),
        SupportArg::Pin => {
            let samples = surface_samples(
                &object.mesh,
                &object.faces,
                config.planner.sample_step_m,
                config.planner.edge_margin_m,
            );
            pin_placements(
                &object,
                &samples,
                &PinParameters {
                    length_m: pin_length,
                    mu,
                    radius_m: config.pin.radius_m,
                    tip: cell_sim::PinTip::of_cell(config),
                    choice: crate::placement::LeanChoice::of_cell(config),
                },
            )
        }
    });
    let support = match command.support {
        SupportArg::Planar => "planar",
        SupportArg::Pin => "pin",
    };
    // The planner's model is the one these placements were made under.
    let models = PhysicsModels::of_cell(config, mu);
    let robust = command.support == SupportArg::Pin && config.planner.robust_placements;
    let shape = if command.physics || robust {
        Some(
            cell_sim::PartShape::load(command.object, scale)
                .with_context(|| format!("putting `{}` in the physics world", command.object))?,
        )
    } else {
        None
    };
    let found = list.len();
    let list = match (&shape, robust) {
        (Some(shape), true) => slow("keeping the placements that hold in physics", || {
            keep_robust(&models, shape, list, pin_length)
        }),
        _ => list,
    };
    let checks = match (command.physics, &shape) {
        (true, Some(shape)) => Some(slow("checking placements in the physics world", || {
            physics_checks(&models, shape, &list, pin_length)
        })),
        _ => None,
    };
    let check = |i: usize| checks.as_ref().map(|c| &c[i]);
    if command.json {
        return Ok(json!({
            "object": command.object,
            "support": support,
            "pin_length_m": pin_length,
            "found": found,
            "robust_only": robust,
            "placements": list
                .iter()
                .enumerate()
                .map(|(i, p)| placement_json(p, check(i)))
                .collect::<Vec<_>>(),
        })
        .to_string());
    }
    let found = Found {
        list: &list,
        found,
        robust,
        checks: checks.as_deref(),
        shape: shape.as_ref(),
    };
    Ok(placements_text(
        config,
        command,
        &found,
        (scale, mu, support),
    ))
}

/// What `planner placements` found: the placements it lists (all found, or with
/// `robust` those that hold in physics), how many were found, and each one's physics
/// check with the body it was checked with, when asked for.
struct Found<'a> {
    list: &'a [Placement],
    found: usize,
    robust: bool,
    checks: Option<&'a [(PhysicsCheck, [bool; 2])]>,
    shape: Option<&'a cell_sim::PartShape>,
}

/// Each placement's drift in physics under both models, and whether it holds nudged.
fn physics_checks(
    models: &PhysicsModels,
    shape: &cell_sim::PartShape,
    list: &[Placement],
    pin_length: f64,
) -> Vec<(PhysicsCheck, [bool; 2])> {
    use rayon::prelude::*;
    list.par_iter()
        .map(|p| {
            let check = check_placement(models, shape, p, pin_length);
            let disturbed = [models.planner, models.cell]
                .map(|m| holds_when_disturbed(m, models, shape, p, pin_length));
            (check, disturbed)
        })
        .collect()
}

/// The table `planner placements` prints.
fn placements_text(
    config: &CellConfig,
    command: &PlacementsCommand,
    found: &Found,
    (scale, mu, support): (f64, f64, &str),
) -> String {
    let mut out = format!(
        "{} {support} placements of `{}` (scale {scale}):\n",
        found.list.len(),
        command.object
    );
    if found.robust {
        out.push_str(&format!(
            "({} of the {} found hold in physics as placed, under the planner's model and the cell's, and nudged by 1 mm and 1° under the {}'s: [planner] robust_placements, robust_model)\n",
            found.list.len(),
            found.found,
            config.planner.robust_model
        ));
    }
    out.push_str("  id  up (object frame)          COM height  d/h");
    if found.checks.is_some() {
        out.push_str("    drift, planner model    drift, cell             disturbed");
    }
    out.push('\n');
    let drift = |d: &cell_sim::Drift| {
        let verdict = if d.stable { "stable" } else { "moves" };
        format!("{:>6.2} mm {:>5.2}° {verdict:<6}", d.drift_mm, d.drift_deg)
    };
    for (i, p) in found.list.iter().enumerate() {
        let up = p.pose.rotation.inverse() * Vector3::z();
        out.push_str(&format!(
            "  {:>2}  [{:>6.3}, {:>6.3}, {:>6.3}]   {:>6.1} mm  {:.3}",
            p.id,
            up.x,
            up.y,
            up.z,
            p.com.z * 1e3,
            p.stability_margin
        ));
        if let Some((c, disturbed)) = found.checks.map(|c| &c[i]) {
            out.push_str(&format!(
                "  {}  {}  {}",
                drift(&c.planner_model),
                drift(&c.cell),
                match disturbed {
                    [true, true] => "holds disturbed",
                    [false, true] => "holds disturbed (cell only)",
                    [true, false] => "holds disturbed (planner model only)",
                    [false, false] => "moves disturbed",
                }
            ));
        }
        out.push('\n');
    }
    if let (Some(checks), Some(shape)) = (found.checks, found.shape) {
        out.push_str(&physics_summary(config, checks, shape, mu));
    }
    out.trim_end().to_string()
}

/// The physics lines under the table: the body's pieces and the verdicts' tally.
fn physics_summary(
    config: &CellConfig,
    checks: &[(PhysicsCheck, [bool; 2])],
    shape: &cell_sim::PartShape,
    mu: f64,
) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "physics body: {} convex piece(s) holding {:.1} % of the solid's volume{}\n",
        shape.pieces.len(),
        shape.decomposition_volume_ratio * 100.0,
        if shape.decomposition_volume_ratio == 1.0 {
            " (exact)"
        } else {
            " (a mesh file's convex decomposition: its drifts carry that error)"
        }
    ));
    let stable = |f: fn(&PhysicsCheck) -> bool| checks.iter().filter(|c| f(&c.0)).count();
    out.push_str(&format!(
        "physics ({:.0} s each, moved < {} mm and {}°): {} of {} stable under the planner's model (frictionless table, pin μ {}), {} under the cell's (table μ {}, part μ {}, pin μ {}); the {} pin of {:.1} mm radius in both; disturbed by 1 mm and 1°, {} hold under the planner's model and {} under the cell's\n",
        cell_sim::CHECK_DURATION_S,
        cell_sim::STABLE_MM,
        cell_sim::STABLE_DEG,
        stable(|c| c.planner_model.stable),
        checks.len(),
        mu,
        stable(|c| c.cell.stable),
        config.physics.table_friction,
        config.physics.part_friction,
        config.physics.pin_friction,
        config.pin.tip,
        config.pin.radius_m * 1e3,
        checks.iter().filter(|c| c.1[0]).count(),
        checks.iter().filter(|c| c.1[1]).count(),
    ));
    out
}

/// `planner grasps`: the object's grasps in the object frame.
pub fn grasps(
    config: &CellConfig,
    object: &str,
    scale: Option<f64>,
    density: Option<u32>,
    as_json: bool,
) -> anyhow::Result<String> {
    let density = density.unwrap_or(config.planner.grasp_density);
    if !(1..=64).contains(&density) {
        bail!("--density {density} is outside 1 … 64");
    }
    let scale = scale.unwrap_or(config.planner.object_scale);
    let model = slow(&format!("loading {object}"), || {
        ObjectModel::load(object, scale)
    })?;
    let gripper = GripperModel::new(config.gripper.clone());
    let list = slow("computing grasps", || {
        plan_grasps(&model, &gripper, &grasp_parameters(config, density))
    });
    if as_json {
        let grasps: Vec<Value> = list
            .iter()
            .map(|g| {
                json!({
                    "id": g.id,
                    "center_m": point(&g.center),
                    "approach": vector(&g.approach),
                    "jaw_axis": vector(&g.jaw_axis),
                    "width_m": g.width_m,
                    "contacts_m": g.contacts.iter().map(point).collect::<Vec<_>>(),
                })
            })
            .collect();
        return Ok(json!({ "object": object, "density": density, "grasps": grasps }).to_string());
    }
    let widths = list.iter().map(|g| g.width_m);
    let (lo, hi) = widths.fold((f64::INFINITY, 0.0f64), |(lo, hi), w| {
        (lo.min(w), hi.max(w))
    });
    Ok(format!(
        "{} grasps of `{object}` at density {density} (jaw widths {:.1} … {:.1} mm)",
        list.len(),
        lo * 1e3,
        hi * 1e3
    ))
}

/// Grasp generation settings of a cell.
pub fn grasp_parameters(config: &CellConfig, density: u32) -> GraspParameters {
    GraspParameters {
        density,
        sample_step_m: config.planner.grasp_sample_step_m,
        edge_margin_m: config.planner.edge_margin_m,
        mu: config.planner.friction_mu,
        clearance_m: 0.002,
    }
}

/// `planner export-mesh`: the object-frame mesh as binary STL.
pub fn export_mesh(
    config: &CellConfig,
    object: &str,
    scale: Option<f64>,
    out: &Path,
) -> anyhow::Result<String> {
    let scale = scale.unwrap_or(config.planner.object_scale);
    let model = ObjectModel::load(object, scale)?;
    mesh_file::write_stl(&model.mesh, out).with_context(|| format!("writing {}", out.display()))?;
    Ok(format!(
        "wrote {} ({} triangles, volume {:.3e} m³, centre of mass [{:.4}, {:.4}, {:.4}] m)",
        out.display(),
        model.mesh.triangles.len(),
        model.volume_m3,
        model.com.x,
        model.com.y,
        model.com.z
    ))
}
