//! The `[planner]` section: placements and grasps, motion and searches.

use super::checker::Checker;
use crate::cell::CellConfig;

/// The `[planner]` section.
pub fn check_planner(c: &mut Checker, config: &CellConfig) {
    check_placements_and_grasps(c, config);
    check_planner_motion(c, config);
}

/// How the planner finds placements and grasps.
fn check_placements_and_grasps(c: &mut Checker, config: &CellConfig) {
    let p = &config.planner;
    c.range(
        "planner.sample_step_m",
        p.sample_step_m,
        0.0005,
        0.05,
        false,
        "m",
    );
    c.range(
        "planner.edge_margin_m",
        p.edge_margin_m,
        0.0,
        0.05,
        false,
        "m",
    );
    c.range(
        "planner.stability_margin",
        p.stability_margin,
        0.0,
        1.0,
        false,
        "(d/h)",
    );
    c.positive("planner.friction_mu", p.friction_mu, 2.0, "");
    if p.robust_model != "cell" && p.robust_model != "planner" {
        c.fail(
            "planner.robust_model",
            format!("{:?}", p.robust_model),
            "must be \"cell\" (the cell file's frictions) or \"planner\" (a frictionless table)",
        );
    }
    if p.lean_choice != "paper" && p.lean_choice != "margin" {
        c.fail(
            "planner.lean_choice",
            format!("{:?}", p.lean_choice),
            "must be \"paper\" (the highest centre of mass) or \"margin\" (the widest support margin)",
        );
    }
    c.count("planner.grasp_density", p.grasp_density, 1, 64);
    c.range(
        "planner.grasp_sample_step_m",
        p.grasp_sample_step_m,
        0.001,
        0.1,
        false,
        "m",
    );
    c.count("planner.yaw_samples", p.yaw_samples, 1, 360);
}

/// How the planner moves the arm and runs its searches.
fn check_planner_motion(c: &mut Checker, config: &CellConfig) {
    let p = &config.planner;
    for (i, v) in p.intermediate_offset_m.iter().enumerate() {
        c.range(
            &format!("planner.intermediate_offset_m[{i}]"),
            *v,
            -2.0,
            2.0,
            false,
            "m",
        );
    }
    c.positive(
        "planner.approach_distance_m",
        p.approach_distance_m,
        0.3,
        "m",
    );
    c.range(
        "planner.lift_distance_m",
        p.lift_distance_m,
        0.0,
        0.5,
        false,
        "m",
    );
    // A motion is checked at discrete steps: a step wider than the pin could jump over it.
    let pin_diameter = 2.0 * config.pin.radius_m;
    let step_limit = if pin_diameter.is_finite() && pin_diameter > 0.0 {
        pin_diameter.min(0.01)
    } else {
        0.01
    };
    c.positive(
        "planner.collision_step_m",
        p.collision_step_m,
        step_limit,
        "m (at most the pin's diameter, so no check steps over the pin)",
    );
    c.range(
        "planner.blend_tolerance_rad",
        p.blend_tolerance_rad,
        0.0,
        0.5,
        false,
        "rad (0 stops at every corner)",
    );
    c.range(
        "planner.object_scale",
        p.object_scale,
        0.1,
        10.0,
        false,
        "(1.0 = 100 %)",
    );
    c.range(
        "planner.stall_timeout_s",
        p.stall_timeout_s,
        0.5,
        3600.0,
        false,
        "s",
    );
    c.range(
        "planner.plan_timeout_s",
        p.plan_timeout_s,
        0.0,
        600.0,
        true,
        "s",
    );
    c.count("planner.alternatives", p.alternatives, 1, 10);
    if p.held_part != "put_down" && p.held_part != "plan_from_hand" {
        c.fail(
            "planner.held_part",
            format!("{:?}", p.held_part),
            "must be \"put_down\" (the cell puts a part left in the hand down first) or \"plan_from_hand\" (the next task that moves it on starts from the grip)",
        );
    }
}
