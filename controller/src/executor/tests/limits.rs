//! Property tests: what the checks accept, the control loop executes within the limits.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::*;
use crate::driver::Joints;

/// Runs one accepted plan to its end against an arm that follows exactly; asserts that
/// every tick's command stays within position, speed and acceleration limits. The
/// acceleration bound allows the velocity step the continuity check permits at the
/// plan's start.
fn assert_executes_within_limits(ex: &mut Executor, plan: u64, limits: &MotionLimits) {
    assert_runs_within_limits(ex, plan, limits, |_, _, _| {});
}

/// As [`assert_executes_within_limits`], with `operator` called before every tick (the
/// tick's number, the executor, the measurement) to give orders.
fn assert_runs_within_limits(
    ex: &mut Executor,
    plan: u64,
    limits: &MotionLimits,
    mut operator: impl FnMut(usize, &mut Executor, &DriverState),
) {
    let start_step = CellConfig::default()
        .executor
        .velocity_continuity_tolerance_rad_s
        .max()
        / DT;
    let mut measured = following(ex.command());
    let mut previous = *ex.command();
    for tick in 0..200_000 {
        operator(tick, ex, &measured);
        let command = ex.tick(DT, &measured);
        measured = following(&command);
        for j in 0..6 {
            let (q, v) = (command.positions_rad[j], command.velocities_rad_s[j]);
            assert!(
                q >= limits.lower_rad[j] - 1e-9 && q <= limits.upper_rad[j] + 1e-9,
                "J{} at {q} rad",
                j + 1
            );
            assert!(
                v.abs() <= limits.velocity_rad_s[j] * (1.0 + 1e-6),
                "J{} at {v} rad/s",
                j + 1
            );
            let a = (v - previous.velocities_rad_s[j]).abs() / DT;
            assert!(
                a <= limits.acceleration_rad_s2[j] * (1.0 + 1e-6) + start_step,
                "J{} at {a} rad/s²",
                j + 1
            );
        }
        previous = command;
        assert_ne!(ex.mode(), ExecutorMode::Fault);
        if ex.status().last_done_plan == plan {
            return;
        }
    }
    panic!("plan {plan} never finished");
}

/// A random smooth motion from HOME, within half the speed and acceleration limits,
/// sampled at random times.
fn random_valid_segment(rng: &mut StdRng, plan: u64, limits: &MotionLimits) -> TrajectorySegment {
    random_segment_within(rng, plan, limits, 0.5)
}

/// A random smooth motion from HOME within `share` of the speed and acceleration limits.
fn random_segment_within(
    rng: &mut StdRng,
    plan: u64,
    limits: &MotionLimits,
    share: f64,
) -> TrajectorySegment {
    let duration = rng.random_range(0.5..4.0);
    let mut amplitude = [0.0; 6];
    let mut k = [0.0; 6];
    for j in 0..6 {
        k[j] = rng.random_range(1..=3) as f64;
        let w = k[j] * std::f64::consts::PI / duration;
        let room = (limits.upper_rad[j] - HOME[j]).min(HOME[j] - limits.lower_rad[j]) / 2.0;
        let most = (share * limits.velocity_rad_s[j] / w)
            .min(share * limits.acceleration_rad_s2[j] / (w * w))
            .min(room * 0.9);
        amplitude[j] = rng.random_range(-most..most);
    }
    // Spacing from the minimum interval up to 50 ms, never more knots than fit.
    let shortest = limits.min_interval_s.max(duration / 250.0);
    let mut times = vec![0.0];
    while *times.last().unwrap() < duration {
        let next = times.last().unwrap() + rng.random_range(shortest..0.05);
        times.push(if duration - next < shortest {
            duration
        } else {
            next
        });
    }
    segment_through(plan, &times, |t, j| {
        let om = k[j] * std::f64::consts::PI / duration;
        (
            amplitude[j] * (1.0 - (om * t).cos()),
            amplitude[j] * om * (om * t).sin(),
        )
    })
}

#[test]
fn random_valid_segments_are_accepted_and_run_within_the_limits() {
    let limits = limits();
    let mut rng = StdRng::seed_from_u64(140);
    for plan in 1..=200 {
        let (mut ex, _) = setup();
        let s = random_valid_segment(&mut rng, plan, &limits);
        let count = s.waypoint_count;
        if let Err(why) = submit(&mut ex, Box::new(s)) {
            panic!("plan {plan} ({count} waypoints) refused: {why}");
        }
        assert_executes_within_limits(&mut ex, plan, &limits);
    }
}

#[test]
fn whatever_random_segment_is_accepted_runs_within_the_limits() {
    // Knots anywhere near HOME with speeds up to 1.5× the limits and random spacing: most
    // are refused; the ones that pass must execute safely.
    let limits = limits();
    let mut rng = StdRng::seed_from_u64(1414);
    let mut accepted = 0;
    for plan in 1..=3000 {
        let n = rng.random_range(2..=12);
        // How wild this one is: small ones mostly pass, large ones mostly fail.
        let wild: f64 = rng.random_range(0.0..1.0f64).powi(3);
        let mut s = TrajectorySegment {
            plan_id: plan,
            waypoint_count: n as u32,
            ..TrajectorySegment::default()
        };
        let mut t = 0.0;
        for i in 0..n {
            let mut w = Waypoint {
                time_from_start_s: t,
                positions_rad: HOME,
                ..Waypoint::default()
            };
            for j in 0..6 {
                if i > 0 {
                    w.positions_rad[j] += wild * rng.random_range(-0.5..0.5);
                    w.velocities_rad_s[j] =
                        wild * rng.random_range(-1.5..1.5) * limits.velocity_rad_s[j];
                }
            }
            if i + 1 == n && rng.random_bool(0.5) {
                w.velocities_rad_s = [0.0; 6];
            }
            s.waypoints[i] = w;
            t += rng.random_range(0.0005..0.5);
        }
        let (mut ex, _) = setup();
        if submit(&mut ex, Box::new(s)).is_ok() {
            accepted += 1;
            assert_executes_within_limits(&mut ex, plan, &limits);
        }
    }
    // Enough of both kinds for the property to mean something.
    assert!(
        (100..2900).contains(&accepted),
        "{accepted} of 3000 random segments accepted"
    );
}

/// Plan `plan`'s one segment with knots at `times`, joint `j` at HOME + `motion(t, j)`
/// (position and velocity).
fn segment_through(
    plan: u64,
    times: &[f64],
    motion: impl Fn(f64, usize) -> (f64, f64),
) -> TrajectorySegment {
    let mut s = TrajectorySegment {
        plan_id: plan,
        waypoint_count: times.len() as u32,
        ..TrajectorySegment::default()
    };
    for (i, &t) in times.iter().enumerate() {
        let mut w = Waypoint {
            time_from_start_s: t,
            positions_rad: HOME,
            ..Waypoint::default()
        };
        for j in 0..6 {
            let (q, v) = motion(t, j);
            w.positions_rad[j] += q;
            w.velocities_rad_s[j] = v;
        }
        s.waypoints[i] = w;
    }
    s
}

/// A rest-to-rest trapezoid on every joint on one clock (accelerate, cruise, decelerate),
/// the fastest joint at 95 % of its speed and acceleration limits: the motion that asks
/// most of a stop, since while it decelerates at its limit a slower clock can only ask
/// for more. Knots sit on the phase boundaries, so the cubics are the motion exactly.
fn random_trapezoid(rng: &mut StdRng, plan: u64, limits: &MotionLimits) -> TrajectorySegment {
    let share = 0.95;
    let reach = (0..6)
        .map(|j| limits.velocity_rad_s[j] / limits.acceleration_rad_s2[j])
        .fold(f64::INFINITY, f64::min);
    let t_acc = reach * rng.random_range(0.5..1.0);
    // No cruise at all, or long enough for knots at least the minimum interval apart.
    let t_cruise = match rng.random_range(0.0..1.0) {
        t if t < 0.1 => 0.0,
        t => t,
    };
    let mut accel = [0.0; 6];
    for j in 0..6 {
        let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let mut a = share * limits.acceleration_rad_s2[j] * rng.random_range(0.2..1.0);
        // The whole move must stay within the joint's range from HOME.
        let room = (limits.upper_rad[j] - HOME[j]).min(HOME[j] - limits.lower_rad[j]) * 0.9;
        let travel = a * t_acc * (t_acc + t_cruise);
        if travel > room {
            a *= room / travel;
        }
        accel[j] = sign * a;
    }
    let ends = [0.0, t_acc, t_acc + t_cruise, 2.0 * t_acc + t_cruise];
    let state = |t: f64, j: usize| -> (f64, f64) {
        let (a, v) = (accel[j], accel[j] * t_acc);
        if t <= ends[1] {
            (0.5 * a * t * t, a * t)
        } else if t <= ends[2] {
            (0.5 * a * t_acc * t_acc + v * (t - ends[1]), v)
        } else {
            let u = t - ends[2];
            let at_cruise_end = 0.5 * a * t_acc * t_acc + v * t_cruise;
            (at_cruise_end + v * u - 0.5 * a * u * u, v - a * u)
        }
    };
    let mut times = vec![0.0];
    for phase in 0..3 {
        let n = 6;
        for k in 1..=n {
            let t = ends[phase] + (ends[phase + 1] - ends[phase]) * k as f64 / n as f64;
            if t > times[times.len() - 1] + 1e-6 {
                times.push(t);
            }
        }
    }
    let mut s = segment_through(plan, &times, state);
    s.waypoints[times.len() - 1].velocities_rad_s = [0.0; 6];
    s
}

/// A stop, a hold or a speed change at a random moment of a random accepted motion that
/// uses up to 95 % of the speed and acceleration limits (smooth sines and trapezoids):
/// every tick stays within the limits (the deceleration shares the acceleration limit
/// with the path's own), a stop stands within the distance it predicted, and a held or
/// slowed plan still finishes.
#[test]
fn stops_holds_and_speed_changes_at_random_moments_keep_the_limits() {
    let limits = limits();
    let mut rng = StdRng::seed_from_u64(2121);
    let (mut stops, mut holds, mut speeds) = (0, 0, 0);
    for plan in 1..=300 {
        let (mut ex, _) = setup();
        let s = if plan % 2 == 0 {
            random_trapezoid(&mut rng, plan, &limits)
        } else {
            random_segment_within(&mut rng, plan, &limits, 0.95)
        };
        let duration = s.waypoints[s.waypoint_count as usize - 1].time_from_start_s;
        submit(&mut ex, Box::new(s)).unwrap();
        let at = rng.random_range(0..(duration / DT) as usize);
        let kind = rng.random_range(0..3);
        let fraction = rng.random_range(0.0..1.0);
        // Where the command was when the stop began, what it predicted, and the largest
        // travel of any joint from there.
        let mut stop_from: Option<(Joints, f64)> = None;
        let mut travel: f64 = 0.0;
        let mut stood = false;
        assert_runs_within_limits(&mut ex, plan, &limits, |tick, ex, measured| {
            if let Some((from, _)) = stop_from.filter(|_| !stood) {
                let q = ex.command().positions_rad;
                for j in 0..6 {
                    travel = travel.max((q[j] - from[j]).abs());
                }
                stood |= ex.mode() == ExecutorMode::Holding;
            }
            if tick == at {
                let from = ex.command().positions_rad;
                match kind {
                    0 => ex.apply(Order::Stop, measured).unwrap(),
                    1 => ex.apply(Order::Hold, measured).unwrap(),
                    _ => ex.apply(Order::Speed(fraction), measured).unwrap(),
                };
                if kind < 2 {
                    stop_from = Some((from, ex.status().stop_distance_rad));
                }
            }
            // A held arm resumes after it stood a while; a stopped plan is over (the
            // loop below ends it).
            if kind == 1 && stood && ex.mode() == ExecutorMode::Holding && tick > at + 100 {
                ex.apply(Order::Resume, measured).unwrap();
            }
            if kind == 0 && stood {
                // Ends the run: the plan counts as finished for the limit check.
                ex.last_done_plan = plan;
            }
        });
        if let Some((_, predicted)) = stop_from {
            assert!(predicted >= 0.0, "plan {plan}: no prediction");
            assert!(
                travel <= predicted + 1e-9,
                "plan {plan}: the stop travelled {travel} rad, {predicted} predicted"
            );
        }
        match kind {
            0 => stops += 1,
            1 => holds += 1,
            _ => speeds += 1,
        }
    }
    assert!(
        stops > 50 && holds > 50 && speeds > 50,
        "{stops} {holds} {speeds}"
    );
}
