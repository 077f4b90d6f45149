//! Control loop timing: wake-up lateness of the executor's loop at 250 Hz and 1 kHz,
//! against cyclictest (Debian rt-tests) measuring the platform at the same rate in the
//! same run. Run with `cargo bench -p cell-controller --bench loop_timing`;
//! LOOP_BENCH_SECONDS sets the duration per rate (default 30).

use std::process::Command;
use std::time::Duration;

use cell_config::CellConfig;
use cell_config::robot::{GripperModel, RobotModel};
use cell_controller::driver::{RobotDriver, SimDriver};
use cell_controller::executor::control_loop::{self, Channels, LoopSettings};
use cell_controller::executor::{Executor, ExecutorSettings};
use cell_controller::trajectory::JointLimits;
use cell_ipc::ServiceNames;
use nalgebra::Isometry3;

struct Figures {
    p50_us: f64,
    p99_us: f64,
    max_us: f64,
    extra: String,
}

fn run_loop(rate_hz: f64, seconds: u64) -> Figures {
    let config = CellConfig::default();
    let robot = RobotModel::builtin().expect("robot");
    let limits = JointLimits {
        lower_rad: robot.lower_limits(),
        upper_rad: robot.upper_limits(),
        velocity_rad_s: robot.velocity_limits(),
    };
    let home = [0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];
    let driver = SimDriver::new(
        robot,
        GripperModel::new(config.gripper.clone()),
        Isometry3::identity(),
        home,
    );
    let settings = ExecutorSettings {
        path_tolerance_rad: 0.05,
        continuity_tolerance_rad: 0.01,
        stop_deceleration_rad_s2: config.robot.acceleration_limits_rad_s2,
        time_scale_rate: 1.0,
        stroke_m: 0.085,
        queue_capacity: 8,
    };
    let executor = Executor::new(settings, limits, &driver.state());
    let channels = Channels::new(16);
    let loop_settings = LoopSettings {
        rate_hz,
        realtime_priority: config.executor.realtime_priority,
        cpu: -1,
        names: ServiceNames::new(&format!("bench-{}", std::process::id())),
        arm: "bench".into(),
    };
    let handle = control_loop::spawn(
        executor,
        Box::new(driver),
        loop_settings,
        channels.clone(),
        None,
    )
    .expect("spawn");
    std::thread::sleep(Duration::from_secs(seconds));
    channels
        .stop
        .store(true, std::sync::atomic::Ordering::Relaxed);
    let report = control_loop::join(handle).expect("loop");
    let us = |v: Option<f64>| v.unwrap_or(f64::NAN) * 1e6;
    Figures {
        p50_us: us(report.lateness.quantile(0.5)),
        p99_us: us(report.lateness.quantile(0.99)),
        max_us: us(report.lateness.max()),
        extra: format!(
            "{} ticks, {} overruns, max period deviation {:.0} µs, {}",
            report.ticks,
            report.overruns,
            report.max_jitter_s * 1e6,
            if report.realtime {
                "SCHED_FIFO"
            } else {
                "no real-time priority"
            }
        ),
    }
}

/// cyclictest at the same rate and priority, histogram mode; `None` when not installed.
fn run_cyclictest(rate_hz: f64, seconds: u64, priority: u32) -> Option<Figures> {
    let interval_us = (1e6 / rate_hz).round() as u64;
    let out = Command::new("cyclictest")
        .args([
            "-m",
            "-q",
            "-p",
            &priority.to_string(),
            "-i",
            &interval_us.to_string(),
            "-D",
            &format!("{seconds}s"),
            "-h",
            "50000",
        ])
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut bins: Vec<(u64, u64)> = Vec::new();
    let mut max = None;
    for line in text.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if let [us, count] = fields[..]
            && let (Ok(us), Ok(count)) = (us.parse::<u64>(), count.parse::<u64>())
        {
            bins.push((us, count));
        }
        if let Some(rest) = line.strip_prefix("# Max Latencies:") {
            max = rest
                .split_whitespace()
                .next()
                .and_then(|v| v.parse::<f64>().ok());
        }
    }
    let total: u64 = bins.iter().map(|b| b.1).sum();
    if total == 0 {
        return None;
    }
    let quantile = |p: f64| {
        let target = (total as f64 * p).ceil() as u64;
        let mut seen = 0;
        bins.iter()
            .find(|(_, c)| {
                seen += c;
                seen >= target
            })
            .map_or(f64::NAN, |(us, _)| *us as f64)
    };
    Some(Figures {
        p50_us: quantile(0.5),
        p99_us: quantile(0.99),
        max_us: max.unwrap_or(f64::NAN),
        extra: format!("{total} samples"),
    })
}

fn main() {
    let seconds: u64 = std::env::var("LOOP_BENCH_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(30);
    let priority = CellConfig::default().executor.realtime_priority;
    println!(
        "control loop wake-up lateness, {seconds} s per rate, no rerun logging (not built yet)"
    );
    println!(
        "{:<10} {:<12} {:>9} {:>9} {:>10}  details",
        "rate", "who", "p50 µs", "p99 µs", "max µs"
    );
    for rate in [250.0, 1000.0] {
        let ours = run_loop(rate, seconds);
        println!(
            "{:<10} {:<12} {:>9.0} {:>9.0} {:>10.0}  {}",
            format!("{rate} Hz"),
            "executor",
            ours.p50_us,
            ours.p99_us,
            ours.max_us,
            ours.extra
        );
        match run_cyclictest(rate, seconds, priority) {
            Some(c) => {
                println!(
                    "{:<10} {:<12} {:>9.0} {:>9.0} {:>10.0}  {}",
                    "", "cyclictest", c.p50_us, c.p99_us, c.max_us, c.extra
                );
                println!(
                    "{:<10} {:<12} {:>9.2} {:>9.2} {:>10.2}  executor / cyclictest",
                    "",
                    "ratio",
                    ours.p50_us / c.p50_us.max(1.0),
                    ours.p99_us / c.p99_us.max(1.0),
                    ours.max_us / c.max_us.max(1.0)
                );
            }
            None => println!(
                "{:<10} cyclictest not available (apt-get install rt-tests): no baseline",
                ""
            ),
        }
    }
}
