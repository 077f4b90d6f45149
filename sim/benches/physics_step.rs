//! What the physics costs a control tick: the wall time of one tick's steps (at the
//! default cell's 1 kHz physics under a 250 Hz loop: 4 steps of 8 substeps), with the
//! part resting and with the hand carrying it, against the 4 ms tick it must fit in; and
//! a 3 s placement check (the planner's robustness filter runs two per pin placement).
//!
//! `cargo bench -p cell-sim --bench physics_step`

use std::time::Instant;

use cell_config::CellConfig;
use cell_robot::GripperModel;
use cell_sim::{
    CHECK_DURATION_S, JawCommand, PartShape, Scene, World, WorldSettings, placement_drift,
};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

const TICKS: usize = 5_000;

fn percentiles(mut ns: Vec<f64>) -> (f64, f64, f64) {
    ns.sort_by(f64::total_cmp);
    let at = |q: f64| ns[((ns.len() - 1) as f64 * q) as usize];
    (at(0.5), at(0.99), ns[ns.len() - 1])
}

fn main() {
    let cell = CellConfig::default();
    let tick_s = 1.0 / cell.executor.rate_hz;
    let steps = ((cell.physics.rate_hz * tick_s) - 1e-9).ceil() as usize;
    let settings = WorldSettings {
        dt_s: tick_s / steps as f64,
        ..WorldSettings::cell(&cell)
    };
    let part = PartShape::load("3t2s", 1.0).unwrap();
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let tcp_over = |x: f64, z: f64| {
        Isometry3::from_parts(nalgebra::Translation3::new(x, 0.015, z), down)
            * Isometry3::translation(0.0, 0.0, -cell.gripper.tcp_offset_m)
    };
    println!(
        "physics per control tick: {steps} steps of {:.2} ms, {} substeps each, {} ticks per case",
        settings.dt_s * 1e3,
        settings.substeps,
        TICKS
    );
    println!(
        "{:<34} {:>10} {:>10} {:>10} {:>14}",
        "case", "p50 µs", "p99 µs", "max µs", "p99 / tick"
    );
    for (name, carry) in [
        ("part resting, hand above it", false),
        ("hand closed on the part, lifting", true),
    ] {
        let mut world = World::new(&Scene::of_cell(&cell, [0.0; 3]), settings);
        world.add_hand(GripperModel::new(cell.gripper.clone()));
        world.place_part(&part, &Isometry3::translation(0.5, 0.0, 0.0));
        let grasp = tcp_over(0.515, 0.045);
        let jaw = |close| JawCommand {
            width_m: if close { 0.03 } else { 0.085 },
            close,
            driven: false,
        };
        // Bring the hand in and (when carrying) close it before timing.
        let approach = if carry { grasp } else { tcp_over(0.515, 0.2) };
        for _ in 0..250 {
            for _ in 0..steps {
                world.step_hand(&approach, jaw(carry));
            }
        }
        assert_eq!(
            world.part_held(),
            carry,
            "{name}: the grasp did not go as staged"
        );
        let mut ns = Vec::with_capacity(TICKS);
        for k in 0..TICKS {
            let lift = if carry {
                0.1 * (k as f64 / TICKS as f64)
            } else {
                0.0
            };
            let flange = Isometry3::translation(0.0, 0.0, lift) * approach;
            let t = Instant::now();
            for _ in 0..steps {
                world.step_hand(&flange, jaw(carry));
            }
            ns.push(t.elapsed().as_nanos() as f64);
        }
        let (p50, p99, max) = percentiles(ns);
        println!(
            "{name:<34} {:>10.1} {:>10.1} {:>10.1} {:>13.3}x",
            p50 / 1e3,
            p99 / 1e3,
            max / 1e3,
            p99 / (tick_s * 1e9)
        );
    }
    // The robustness filter's unit of work: one 3 s watch of a resting placement.
    let check = WorldSettings {
        dt_s: 1e-3,
        substeps: 4,
        ..WorldSettings::cell(&cell)
    };
    let scene = Scene {
        pin: None,
        ..Scene::of_cell(&cell, [0.0; 3])
    };
    let runs = 20;
    let t = Instant::now();
    for _ in 0..runs {
        placement_drift(
            &scene,
            check,
            &part,
            &Isometry3::translation(0.5, 0.0, 0.0),
            CHECK_DURATION_S,
        );
    }
    println!(
        "a {CHECK_DURATION_S:.0} s placement check (1 ms steps, 4 substeps): {:.1} ms of wall time ({:.0}x faster than real time)",
        t.elapsed().as_secs_f64() * 1e3 / runs as f64,
        CHECK_DURATION_S / (t.elapsed().as_secs_f64() / runs as f64)
    );
}
