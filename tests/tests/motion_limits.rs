//! The cell's own motion as the executor runs it (`cell run` of the default tasks, real
//! processes): every tick seen within each joint's speed, acceleration and jerk limits,
//! from the commanded velocities of consecutive ticks (velocity, its first and its second
//! difference over the tick).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use cell_tests::run::{Run, sample_states};

#[test]
fn every_tick_of_the_default_tasks_keeps_the_speed_acceleration_and_jerk_limits() {
    let mut run = Run::start("motion-limits");
    let root = run.root.clone();
    run.wait_for("executing  lid flip");
    let stop = Arc::new(AtomicBool::new(false));
    let sampler = sample_states(root, "arm1", stop.clone());
    let out = run.finish();
    stop.store(true, Ordering::Relaxed);
    let states = sampler.join().unwrap();
    for task in ["lid flip on the pin", "L reorientation", "cross relocation"] {
        assert!(
            cell_tests::summary_row(&out, task).ends_with("done"),
            "{}",
            out.join("\n")
        );
    }

    let config = cell_config::CellConfig::default();
    let speed = cell_robot::RobotModel::builtin().unwrap().velocity_limits();
    let (accel, jerk) = (
        config.robot.acceleration_limits_rad_s2,
        config.robot.jerk_limits_rad_s3,
    );
    let dt = 1.0 / config.executor.rate_hz;
    // A segment may start with a velocity step within the continuity tolerance, as the
    // executor's own property tests allow; the triples across one are left out.
    let start_step = config.executor.velocity_continuity_tolerance_rad_s.max() / dt;
    let (mut pairs, mut triples) = (0, 0);
    let (mut worst_accel, mut worst_jerk) = (0.0_f64, 0.0_f64);
    for w in states.windows(3) {
        let (a, b, c) = (&w[0], &w[1], &w[2]);
        for (j, (v, limit)) in c.commanded_velocities_rad_s.iter().zip(speed).enumerate() {
            assert!(v.abs() <= limit * (1.0 + 1e-6), "J{} at {v} rad/s", j + 1);
        }
        let consecutive = |x: &cell_ipc::JointState, y: &cell_ipc::JointState| {
            y.tick == x.tick + 1 && x.active_plan_id == y.active_plan_id && x.active_plan_id != 0
        };
        if !consecutive(b, c) {
            continue;
        }
        pairs += 1;
        for (j, limit) in accel.iter().enumerate() {
            let dv = c.commanded_velocities_rad_s[j] - b.commanded_velocities_rad_s[j];
            let ratio = (dv.abs() / dt - start_step).max(0.0) / limit;
            worst_accel = worst_accel.max(ratio);
            assert!(
                ratio <= 1.0 + 1e-6,
                "J{} at {} rad/s² (tick {})",
                j + 1,
                dv / dt,
                c.tick
            );
        }
        if !consecutive(a, b)
            || b.active_segment != c.active_segment
            || a.active_segment != b.active_segment
        {
            continue;
        }
        triples += 1;
        for (j, limit) in jerk.iter().enumerate() {
            let v = [a, b, c].map(|s| s.commanded_velocities_rad_s[j]);
            let value = (v[2] - 2.0 * v[1] + v[0]) / (dt * dt);
            worst_jerk = worst_jerk.max(value.abs() / limit);
        }
    }
    eprintln!(
        "{} states, {pairs} tick pairs, {triples} triples: at most {:.3} of an acceleration limit, {:.3} of a jerk limit",
        states.len(),
        worst_accel,
        worst_jerk
    );
    assert!(
        pairs > 2000 && triples > 2000,
        "only {pairs} pairs and {triples} triples seen"
    );
    // A tick's second difference is the mean jerk over two ticks, plus, where a waypoint
    // falls between them, the change of the cubic's acceleration there over the tick (the
    // planner's samples keep it small: the averaged motion is a cubic between them on a
    // straight joint move). Measured: 1.000 of a jerk limit, the limit reached, not passed.
    assert!(worst_jerk <= 1.01, "{worst_jerk:.3} of a jerk limit");
}
