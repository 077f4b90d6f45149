//! Plans split into segments: hand-over at boundaries, underruns, late segments.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::*;
use crate::trajectory::sample;

const AMPLITUDE: [f64; 6] = [0.5, 0.3, 0.25, 0.4, -0.3, 0.5];

/// Streams `segments` as a planner would (the queue topped up every tick) and returns
/// the command of every tick until the plan is done.
fn stream(segments: Vec<Box<TrajectorySegment>>) -> Vec<DriverCommand> {
    let (mut ex, _) = setup();
    let plan = segments[0].plan_id;
    let mut pending = segments.into_iter().peekable();
    let mut commands = Vec::new();
    let mut measured = following(ex.command());
    for _ in 0..100_000 {
        while ex.status().queued < 8 {
            let Some(next) = pending.next() else { break };
            submit(&mut ex, next).expect("a segment of a smooth plan");
        }
        let command = ex.tick(DT, &measured);
        measured = following(&command);
        assert_ne!(ex.mode(), ExecutorMode::Fault);
        commands.push(command);
        if ex.status().last_done_plan == plan {
            return commands;
        }
    }
    panic!("the plan never finished");
}

/// Every tick's command equals the unsplit motion sampled at the tick's time.
fn assert_follows_unsplit(commands: &[DriverCommand], whole: &[Waypoint]) {
    let end = whole[whole.len() - 1].time_from_start_s;
    let mut worst: f64 = 0.0;
    for (k, command) in commands.iter().enumerate() {
        let t = ((k + 1) as f64 * DT).min(end);
        let (q, _, _) = sample(whole, t);
        for (commanded, unsplit) in command.positions_rad.iter().zip(q) {
            worst = worst.max((commanded - unsplit).abs());
        }
    }
    assert!(
        worst < 1e-9,
        "commanded path is {worst:e} rad off the unsplit one"
    );
    let last = commands.last().unwrap();
    assert_eq!(last.velocities_rad_s, [0.0; 6]);
}

#[test]
fn a_move_longer_than_a_segment_runs_across_the_split_as_if_whole() {
    // 700 knots: three segments of at most 256, split mid-motion as the planner does.
    let whole = smooth_motion(12.0, 700, AMPLITUDE);
    let segments = split(1, &whole, &[256, 256, 256]);
    assert_eq!(segments.len(), 3);
    let commands = stream(segments);
    assert_follows_unsplit(&commands, &whole);
    // No braking at the boundaries: the plan takes its own duration, to the tick, and
    // one more for the goal check to see the arm at its goal.
    let ticks = 12.0 / DT + 1.0;
    assert!(
        (commands.len() as f64 - ticks).abs() <= 1.0,
        "{} ticks",
        commands.len()
    );
}

#[test]
fn any_split_of_a_smooth_motion_gives_the_same_commanded_path() {
    let mut rng = StdRng::seed_from_u64(14);
    let whole = smooth_motion(8.0, 600, AMPLITUDE);
    for _ in 0..20 {
        let count = rng.random_range(1..=30);
        let mut lengths: Vec<usize> = (0..count).map(|_| rng.random_range(2..=256)).collect();
        // Whatever is left goes in segments of the capacity.
        lengths.extend(std::iter::repeat_n(256, 4));
        let segments = split(2, &whole, &lengths);
        let commands = stream(segments);
        assert_follows_unsplit(&commands, &whole);
    }
}

#[test]
fn an_underrun_mid_motion_stops_on_the_path_and_the_late_segment_resumes_it() {
    let whole = smooth_motion(6.0, 300, AMPLITUDE);
    let mut segments = split(3, &whole, &[150, 256]).into_iter();
    let first = segments.next().unwrap();
    let second = segments.next().unwrap();
    let (mut ex, _) = setup();
    submit(&mut ex, first).unwrap();
    let mut measured = following(ex.command());
    let mut previous = *ex.command();
    let on_path = |q: &Joints| {
        // J1 only moves forward: it says how far along the path the arm is.
        let u = 1.0 - (q[0] - HOME[0]) / AMPLITUDE[0];
        let t = u.clamp(-1.0, 1.0).acos() * 6.0 / std::f64::consts::PI;
        let (expected, _, _) = sample(&whole, t);
        (0..6)
            .map(|j| (q[j] - expected[j]).abs())
            .fold(0.0, f64::max)
    };
    let mut held_for = 0;
    for _ in 0..3000 {
        let command = ex.tick(DT, &measured);
        measured = following(&command);
        assert!(on_path(&command.positions_rad) < 1e-6, "left the path");
        for j in 0..6 {
            let accel = (command.velocities_rad_s[j] - previous.velocities_rad_s[j]).abs() / DT;
            assert!(accel < 20.0, "J{} jumps at {accel} rad/s²", j + 1);
        }
        previous = command;
        if ex.mode() == ExecutorMode::Holding {
            held_for += 1;
            assert_eq!(command.velocities_rad_s, [0.0; 6]);
            if held_for == 250 {
                break;
            }
        }
    }
    assert_eq!(held_for, 250, "the arm never held");
    let held = ex.command().positions_rad;
    // It stopped before the segment's end, not past it.
    let end = whole[149].positions_rad;
    assert!(
        held[0] <= end[0] + 1e-12 && held[0] > end[0] - 0.2,
        "{held:?}"
    );
    submit(&mut ex, second).expect("the late segment continues the plan");
    for _ in 0..5000 {
        let command = ex.tick(DT, &measured);
        measured = following(&command);
        assert!(on_path(&command.positions_rad) < 1e-6, "left the path");
        if ex.status().last_done_plan == 3 {
            break;
        }
    }
    let status = ex.status();
    assert_eq!(
        (status.last_done_plan, status.mode),
        (3, ExecutorMode::Idle)
    );
    assert_eq!(status.last_abort, FailureReason::None);
    assert_eq!(ex.command().positions_rad, whole[299].positions_rad);
}

#[test]
fn a_late_segment_that_never_comes_aborts_the_plan_with_underrun() {
    let whole = smooth_motion(6.0, 300, AMPLITUDE);
    let first = split(4, &whole, &[150, 256]).remove(0);
    let (mut ex, _) = setup();
    submit(&mut ex, first).unwrap();
    let mut measured = following(ex.command());
    let timeout = CellConfig::default().executor.underrun_timeout_s;
    let bound = ((3.0 + 1.5 + timeout + 1.0) / DT) as usize;
    let mut ended = None;
    for tick in 0..bound {
        let command = ex.tick(DT, &measured);
        measured = following(&command);
        if ex.status().last_aborted_plan == 4 {
            ended = Some(tick);
            break;
        }
    }
    assert!(ended.is_some(), "no terminal state within {bound} ticks");
    let status = ex.status();
    assert_eq!(status.last_abort, FailureReason::Underrun);
    assert_eq!(status.mode, ExecutorMode::Idle);
    assert_eq!(ex.command().velocities_rad_s, [0.0; 6]);
}
