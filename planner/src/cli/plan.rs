//! `planner plan`: one request offline, as text or JSON.

use anyhow::{Context, bail};
use cell_config::CellConfig;
use cell_robot::RobotModel;
use nalgebra::Isometry3;
use serde_json::{Value, json};

use crate::motion::MotionPlan;
use crate::plan::{
    PlanReport, PlanRequest, RegraspPlan, RequestPlanner, SupportMode, TablePose, moment_flanges,
};

/// Which intermediate placements `planner plan` may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SupportModeArg {
    Planar,
    Pin,
    Mixed,
}

impl From<SupportModeArg> for SupportMode {
    fn from(value: SupportModeArg) -> Self {
        match value {
            SupportModeArg::Planar => SupportMode::Planar,
            SupportModeArg::Pin => SupportMode::Pin,
            SupportModeArg::Mixed => SupportMode::Mixed,
        }
    }
}

/// Options of `planner plan`.
pub struct PlanCommand<'a> {
    pub object: &'a str,
    pub scale: Option<f64>,
    pub from: &'a str,
    pub to: &'a str,
    pub support: SupportModeArg,
    pub arm: Option<&'a str>,
    pub motion: bool,
    pub json: bool,
    /// With `json`: each move's kind, path and timed waypoints.
    pub waypoints: bool,
    /// Plans to find (1: the first the search finds); the cheapest to execute is reported.
    pub alternatives: usize,
}

/// Parses "x,y,yaw,placement_id" (metres, radians, index).
pub fn parse_table_pose(text: &str, flag: &str) -> anyhow::Result<TablePose> {
    let format = "\"x,y,yaw,placement_id\" in metres, radians and a planar placement index";
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y, yaw, id] = parts[..] else {
        bail!("{flag}: got {} values, expected 4 ({format})", parts.len());
    };
    let number = |s: &str| -> anyhow::Result<f64> {
        let v: f64 = s
            .parse()
            .with_context(|| format!("{flag}: `{s}` is not a number ({format})"))?;
        if !v.is_finite() {
            bail!("{flag}: {v} is not finite ({format})");
        }
        Ok(v)
    };
    let placement = id
        .parse()
        .with_context(|| format!("{flag}: `{id}` is not a placement index ({format})"))?;
    Ok(TablePose {
        x_m: number(x)?,
        y_m: number(y)?,
        yaw_rad: number(yaw)?,
        placement,
    })
}

fn tcp_json(iso: &Isometry3<f64>) -> Value {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    json!({ "translation_m": [t.x, t.y, t.z], "rotation_xyzw": [q.i, q.j, q.k, q.w] })
}

/// Bad input when `pose` is off the cell's table.
fn check_on_table(config: &CellConfig, pose: &TablePose, flag: &str) -> anyhow::Result<()> {
    let [x0, x1] = config.table.x_range_m;
    let [y0, y1] = config.table.y_range_m;
    if !(x0..=x1).contains(&pose.x_m) || !(y0..=y1).contains(&pose.y_m) {
        anyhow::bail!(
            "{flag}: ({}, {}) m is off the table, which spans x {x0} … {x1} m and y {y0} … {y1} m",
            pose.x_m,
            pose.y_m
        );
    }
    Ok(())
}

fn moments_json(planner: &RequestPlanner, report: &PlanReport, plan: &RegraspPlan) -> Vec<Value> {
    let cell = &planner.cell;
    let mut out = Vec::new();
    for (k, t) in plan.transfers.iter().enumerate() {
        let grasp = &report.part.grasps[t.grasp];
        for (kind, node, q) in [
            ("pick", &plan.path[k], &t.pick.grasp),
            ("place", &plan.path[k + 1], &t.place.grasp),
        ] {
            let flange = moment_flanges(cell, &node.world, grasp)[1];
            let tcp = flange * cell.gripper.tcp();
            out.push(json!({ "kind": kind, "grasp": t.grasp, "joints": q, "tcp": tcp_json(&tcp) }));
        }
    }
    out
}

/// `planner plan`: returns the text to print and whether a plan was found.
pub fn plan(
    config: &CellConfig,
    robot: RobotModel,
    command: &PlanCommand,
) -> anyhow::Result<(String, bool)> {
    let arm = arm_of(config, command.arm)?;
    let scale = command.scale.unwrap_or(config.planner.object_scale);
    let request = PlanRequest {
        start: parse_table_pose(command.from, "--from")?,
        goal: parse_table_pose(command.to, "--to")?,
        support: command.support.into(),
        planar_spot_xy: None,
        start_kind: crate::placement::PlacementKind::Planar,
    };
    let mut planner = RequestPlanner::new(config, robot, arm);
    check_on_table(config, &request.start, "--from")?;
    check_on_table(config, &request.goal, "--to")?;
    check_placements_exist(&mut planner, command, &request, scale)?;
    if !(1..=10).contains(&command.alternatives) {
        anyhow::bail!(
            "--alternatives {}: give 1 to 10 plans to compare",
            command.alternatives
        );
    }
    let home = planner.cell.home;
    let reports = match command.alternatives {
        1 => vec![(
            0,
            planner.plan(command.object, scale, &request, command.motion)?,
        )],
        k => planner.alternatives_from(
            command.object,
            scale,
            &request,
            (command.motion, &home),
            k,
        )?,
    };
    let report = &reports[0].1;
    let success = report.success();
    let text = plan_output(&planner, command, &reports);
    Ok((text, success))
}

/// The arm `--arm` names, or the cell's first.
fn arm_of<'a>(
    config: &'a CellConfig,
    name: Option<&str>,
) -> anyhow::Result<&'a cell_config::ArmConfig> {
    Ok(match name {
        Some(name) => config
            .arms
            .iter()
            .find(|a| a.name == name)
            .with_context(|| {
                let names: Vec<&str> = config.arms.iter().map(|a| a.name.as_str()).collect();
                format!(
                    "--arm `{name}` is not an arm of this cell; arms: {}",
                    names.join(", ")
                )
            })?,
        None => &config.arms[0],
    })
}

/// Bad input, not a missing plan: a placement the part does not have.
fn check_placements_exist(
    planner: &mut RequestPlanner,
    command: &PlanCommand,
    request: &PlanRequest,
    scale: f64,
) -> anyhow::Result<()> {
    if let Ok((part, _)) = planner.part(command.object, scale) {
        for (pose, flag) in [(&request.start, "--from"), (&request.goal, "--to")] {
            if pose.placement >= part.planar.len() {
                anyhow::bail!(
                    "{flag}: placement {} is out of range: `{}` has {} planar placements (0 … {}); list them with `planner placements --object {} --support planar`",
                    pose.placement,
                    command.object,
                    part.planar.len(),
                    part.planar.len().saturating_sub(1),
                    command.object
                );
            }
        }
    }
    Ok(())
}

/// What `planner plan` prints of its plans (`reports`, the chosen first): JSON, or the
/// text report with the alternatives compared.
fn plan_output(
    planner: &RequestPlanner,
    command: &PlanCommand,
    reports: &[(usize, PlanReport)],
) -> String {
    let report = &reports[0].1;
    if command.json {
        let mut value = json_report(planner, report);
        if command.waypoints
            && let Some(Ok(motion)) = &report.motion
        {
            value["moves"] = moves_json(motion);
        }
        if command.alternatives > 1 {
            value["alternatives"] = reports
                .iter()
                .map(|(found, r)| alternative_json(planner, *found, r))
                .collect();
        }
        value.to_string()
    } else {
        let mut text = text_report(report);
        if command.alternatives > 1 {
            text.push_str(&format!(
                "\n{} of {} plans found, cheapest first:",
                reports.len(),
                command.alternatives
            ));
            for (i, (found, r)) in reports.iter().enumerate() {
                let a = alternative_json(planner, *found, r);
                let what = match command.motion {
                    true => "of motion",
                    false => "at least (joint-distance bound, no motion planned)",
                };
                text.push_str(&format!(
                    "\n  {}: {:.2} s {what}, {} regrasp(s) (found {})",
                    i + 1,
                    a["cost_s"].as_f64().unwrap_or(f64::NAN),
                    a["regrasps"],
                    found + 1
                ));
            }
        }
        text
    }
}

/// Every move of `motion`: its kind and transfer, the knots it was timed along, and its
/// timed waypoints (times from the move's start; the gripper command where one is given).
fn moves_json(motion: &MotionPlan) -> Value {
    let mut start_s = 0.0;
    motion
        .moves
        .iter()
        .map(|m| {
            let waypoints: Vec<Value> = m
                .waypoints
                .iter()
                .map(|w| {
                    let mut point = json!({ "t": w.time_s, "q": w.positions, "qd": w.velocities });
                    if w.gripper != cell_ipc::GripperCommand::Keep {
                        point["gripper"] = json!({
                            "command": w.gripper.name().to_lowercase(),
                            "width_m": w.gripper_width_m,
                        });
                    }
                    point
                })
                .collect();
            let value = json!({
                "kind": m.kind.name(),
                "transfer": m.transfer,
                "start_s": start_s,
                "duration_s": m.waypoints.last().map_or(0.0, |w| w.time_s),
                "path": m.path,
                "waypoints": waypoints,
            });
            start_s += m.waypoints.last().map_or(0.0, |w| w.time_s);
            value
        })
        .collect()
}

fn json_report(planner: &RequestPlanner, report: &PlanReport) -> Value {
    let t = &report.timings;
    let motion = report.motion.as_ref().and_then(|m| m.as_ref().ok());
    let (sequence, moments, stats) = match &report.plan {
        Ok(plan) => (
            plan.path
                .iter()
                .map(|n| json!({ "kind": n.kind.name(), "placement_id": n.placement, "spot": n.spot }))
                .collect::<Vec<_>>(),
            moments_json(planner, report, plan),
            json!({
                "nodes": plan.stats.nodes,
                "edges": plan.stats.edges,
                "searches": plan.stats.searches,
                "removed_edges": plan.stats.removed_edges,
                "moments_checked": plan.stats.moments_checked,
            }),
        ),
        Err(_) => (Vec::new(), Vec::new(), Value::Null),
    };
    json!({
        "success": report.success(),
        "reason": report.reason_code(),
        "detail": report.reason(),
        "regrasps": report.plan.as_ref().map(|p| p.regrasps()).ok(),
        "sequence": sequence,
        "moments": moments,
        "waypoints": motion.map_or(0, |m: &MotionPlan| m.waypoints().len()),
        "duration_s": motion.map_or(0.0, MotionPlan::duration_s),
        "stats": stats,
        // What the search tried and dropped, with why (rerun shows each under
        // graph/<arm>/rejected when serving).
        "rejected": {
            "banned_transfers": report.rejected.banned.len(),
            "removed_transfers": report.rejected.edges.len(),
            "infeasible_moments": report.rejected.moments.len(),
            "first_places_from_hand": report.rejected.from_hand.len(),
            "lines": report.rejected.lines(),
        },
        "timings_ms": {
            "precompute": t.precompute_ms,
            "graph_build": t.graph_build_ms,
            "search": t.search_ms,
            "motion": t.motion_ms,
            "total": t.total_ms,
        },
    })
}

/// One of several plans: the order the search found it in (0 first), its cost (s: the
/// motion's duration, or without motion the joint-distance bound; `cost_of` says which),
/// regrasps and sequence.
fn alternative_json(planner: &RequestPlanner, found: usize, report: &PlanReport) -> Value {
    let plan = report.plan.as_ref().ok();
    let cost = planner.cost_s(report, &planner.cell.home);
    json!({
        "found": found,
        "cost_s": cost.map(|(c, _)| c),
        "cost_of": cost.map(|(_, motion)| if motion { "motion" } else { "joint_distance_bound" }),
        "regrasps": plan.map(|p| p.regrasps()),
        "sequence": plan.map_or_else(Vec::new, |p| p.path.iter()
            .map(|n| json!({ "kind": n.kind.name(), "placement_id": n.placement, "spot": n.spot }))
            .collect()),
        "grasps": plan.map_or_else(Vec::new, |p| p.transfers.iter().map(|t| t.grasp).collect()),
    })
}

fn text_report(report: &PlanReport) -> String {
    let t = &report.timings;
    let timing = format!(
        "timings: precompute {:.1} ms, graph {:.2} ms, search {:.2} ms, motion {:.1} ms, total {:.1} ms",
        t.precompute_ms, t.graph_build_ms, t.search_ms, t.motion_ms, t.total_ms
    );
    let Ok(plan) = &report.plan else {
        return format!("no plan: {}\n{timing}", report.reason().unwrap_or_default());
    };
    let mut out = format!("planned: {} regrasp(s)\n", plan.regrasps());
    for (k, node) in plan.path.iter().enumerate() {
        out.push_str(&format!(
            "  {k}: {:?} {} placement {} at ({:.3}, {:.3}) m, yaw {:.1}°",
            node.role,
            node.kind.name(),
            node.placement,
            node.spot[0],
            node.spot[1],
            node.spot[2].to_degrees()
        ));
        if let Some(t) = plan.transfers.get(k) {
            out.push_str(&format!("  → grasp {}", t.grasp));
        }
        out.push('\n');
    }
    match &report.motion {
        Some(Ok(m)) => out.push_str(&format!(
            "motion: {} moves, {} waypoints, {:.2} s\n",
            m.moves.len(),
            m.waypoints().len(),
            m.duration_s()
        )),
        Some(Err(e)) => out.push_str(&format!("motion failed: {e}\n")),
        None => {}
    }
    let r = &report.rejected;
    out.push_str(&format!(
        "rejected: {} transfers banned after a motion failure, {} without a grasp at both ends, {} grasp moments infeasible\n",
        r.banned.len(),
        r.edges.len(),
        r.moments.len()
    ));
    for line in r.lines().iter().filter(|l| l.starts_with("banned")) {
        out.push_str(&format!("  {line}\n"));
    }
    out.push_str(&timing);
    out
}
