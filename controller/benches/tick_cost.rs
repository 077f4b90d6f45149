//! What one control tick of the executor's logic costs (`Executor::tick` and the
//! simulated arm's cycle, exact hand), in three situations on the same motion, in the same
//! run, alternating: cruising with the plan's next segment queued (the baseline);
//! ramping, the speed override switching between 30 % and 100 % every 50 ticks (the clock
//! rate bounded by the joints' accelerations every tick); and the underrun watch, the
//! next segment missing, so every tick predicts the stop it would need to stand at the
//! segment's end. Run with `cargo bench -p cell-controller --bench tick_cost`.

use std::time::Instant;

use cell_config::CellConfig;
use cell_controller::driver::RobotDriver;
use cell_controller::executor::setup::{HOME, simulated_arm};
use cell_controller::executor::{Executor, Order};
use cell_controller::trajectory::check_segment;
use cell_ipc::{TrajectorySegment, Waypoint};
use cell_robot::RobotModel;
use nalgebra::Isometry3;

const DT: f64 = 0.004;
/// Ticks measured per round and situation (in the segment's first 6 s of 8).
const TICKS: usize = 1500;
const ROUNDS: usize = 8;

/// Half of a 16 s smooth rest-to-rest motion of every joint (moving fastest where the
/// halves meet), as segment `index` of 2.
fn half(index: u32) -> Box<TrajectorySegment> {
    let mut s = Box::new(TrajectorySegment {
        plan_id: 1,
        segment_index: index,
        segment_count: 2,
        ..TrajectorySegment::default()
    });
    let n = 200;
    let whole = 16.0;
    let amplitude = [0.6, 0.3, 0.3, 0.8, 0.4, 0.9];
    for k in 0..n {
        let t = k as f64 / (n - 1) as f64 * whole / 2.0;
        let u = (t + f64::from(index) * whole / 2.0) / whole;
        let mut w = Waypoint {
            time_from_start_s: t,
            positions_rad: HOME,
            ..Waypoint::default()
        };
        let om = std::f64::consts::PI / whole;
        let phase = std::f64::consts::PI * u;
        for (j, a) in amplitude.iter().enumerate() {
            w.positions_rad[j] += a * (1.0 - phase.cos()) / 2.0;
            w.velocities_rad_s[j] = a * om * phase.sin() / 2.0;
        }
        s.waypoints[k] = w;
    }
    s.waypoint_count = n as u32;
    s
}

/// Nanoseconds of each of `TICKS` ticks in one situation.
fn round(situation: usize) -> Vec<f64> {
    let mut config = CellConfig::default();
    config.physics.enabled = false;
    let robot = RobotModel::builtin().unwrap();
    let limits = cell_controller::executor::setup::motion_limits(
        &config,
        &robot,
        &cell_robot::GripperModel::new(config.gripper.clone()),
        &Isometry3::identity(),
    );
    let (mut ex, mut sim): (Executor, _) =
        simulated_arm(&config, robot, Isometry3::identity()).unwrap();
    let segments = if situation == 2 { 1 } else { 2 };
    for index in 0..segments {
        let s = half(index);
        check_segment(&s, &limits).unwrap();
        ex.submit(s).map_err(|(why, _)| why).unwrap();
    }
    let mut times = Vec::with_capacity(TICKS);
    for k in 0..TICKS {
        if situation == 1 && k % 50 == 0 {
            let speed = if (k / 50) % 2 == 0 { 0.3 } else { 1.0 };
            ex.apply(Order::Speed(speed), &sim.state()).unwrap();
        }
        let start = Instant::now();
        let measured = sim.state();
        let command = ex.tick(DT, &measured);
        sim.cycle(&command, DT);
        times.push(start.elapsed().as_nanos() as f64);
    }
    times
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let names = ["cruise (baseline)", "ramping", "underrun watch"];
    let mut all: [Vec<f64>; 3] = Default::default();
    for _ in 0..ROUNDS {
        for (situation, times) in all.iter_mut().enumerate() {
            times.extend(round(situation));
        }
    }
    println!(
        "executor tick + simulated arm cycle, {ROUNDS} rounds of {TICKS} ticks each, alternating"
    );
    println!(
        "{:<20} {:>9} {:>9} {:>9}",
        "situation", "p50 µs", "p99 µs", "max µs"
    );
    let mut p50s = [0.0; 3];
    for (k, times) in all.iter_mut().enumerate() {
        times.sort_by(f64::total_cmp);
        let (p50, p99, max) = (
            percentile(times, 0.5),
            percentile(times, 0.99),
            times[times.len() - 1],
        );
        p50s[k] = p50;
        println!(
            "{:<20} {:>9.2} {:>9.2} {:>9.2}",
            names[k],
            p50 / 1e3,
            p99 / 1e3,
            max / 1e3
        );
    }
    println!(
        "ratio p50: ramping {:.2}x, underrun watch {:.2}x the baseline",
        p50s[1] / p50s[0],
        p50s[2] / p50s[0]
    );
}
