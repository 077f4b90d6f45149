//! Control loop timing: wake-up lateness of the executor's loop at 250 Hz and 1 kHz,
//! without and with rerun logging (the real logger thread writing an .rrd file at the
//! default state rate), against cyclictest (Debian rt-tests) measuring the platform at the
//! same rate in the same run. Run with `cargo bench -p cell-controller --bench loop_timing`;
//! LOOP_BENCH_SECONDS sets the duration per rate (default 30).

use std::process::Command;
use std::time::Duration;

use cell_config::CellConfig;
use cell_config::recording::{LogOverrides, LogSettings, LogSink};
use cell_config::robot::{GripperModel, RobotModel};
use cell_controller::executor::control_loop::{self, Channels, LoopSettings};
use cell_controller::executor::setup::{self, simulated_arm};
use cell_controller::logging;
use cell_ipc::ServiceNames;
use nalgebra::Isometry3;

struct Figures {
    p50_us: f64,
    p99_us: f64,
    max_us: f64,
    extra: String,
}

/// The tap and the logger thread writing to a scratch .rrd, as in the executor binary.
fn start_logging(config: &CellConfig, robot: &RobotModel, rate_hz: f64) -> logging::Logging {
    let path = std::env::temp_dir().join(format!("loop-bench-{}.rrd", std::process::id()));
    let mut settings =
        LogSettings::resolve(&config.logging, &LogOverrides::default(), "bench").expect("logging");
    settings.sink = LogSink::File(path);
    let gripper = GripperModel::new(config.gripper.clone());
    logging::start(
        &settings,
        "bench",
        robot,
        &gripper,
        Isometry3::identity(),
        rate_hz,
    )
    .expect("logger")
    .expect("file sink")
}

fn run_loop(rate_hz: f64, seconds: u64, logging: bool) -> Figures {
    let config = CellConfig::default();
    let robot = RobotModel::builtin().expect("robot");
    let (tap, logger) = match logging {
        true => {
            let l = start_logging(&config, &robot, rate_hz);
            (Some(l.tap), Some(l.thread))
        }
        false => (None, None),
    };
    let (executor, driver) = simulated_arm(&config, robot, Isometry3::identity());
    let channels = Channels::new(setup::channel_sizes());
    let loop_settings = LoopSettings {
        rate_hz,
        realtime_priority: config.executor.realtime_priority,
        cpu: -1,
        names: ServiceNames::new(&format!("bench-{}", std::process::id())),
        arm: "bench".into(),
        realtime_section: None,
    };
    let handle = control_loop::spawn(
        executor,
        Box::new(driver),
        loop_settings,
        channels.clone(),
        tap,
    )
    .expect("spawn");
    std::thread::sleep(Duration::from_secs(seconds));
    channels
        .stop
        .store(true, std::sync::atomic::Ordering::Relaxed);
    let report = control_loop::join(handle).expect("loop");
    if let Some(logger) = logger {
        logger.join().expect("logger");
    }
    let us = |v: Option<f64>| v.unwrap_or(f64::NAN) * 1e6;
    Figures {
        p50_us: us(report.lateness.quantile(0.5)),
        p99_us: us(report.lateness.quantile(0.99)),
        max_us: us(report.lateness.max()),
        extra: format!(
            "{} ticks, {} overruns, max period deviation {:.0} µs, {} logged, {} dropped, {}",
            report.ticks,
            report.overruns,
            report.max_jitter_s * 1e6,
            report.log_samples,
            report.log_dropped,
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

fn print_ratio(a: &Figures, b: &Figures, what: &str) {
    println!(
        "{:<10} {:<12} {:>9.2} {:>9.2} {:>10.2}  {what}",
        "",
        "ratio",
        a.p50_us / b.p50_us.max(1.0),
        a.p99_us / b.p99_us.max(1.0),
        a.max_us / b.max_us.max(1.0)
    );
}

fn main() {
    let seconds: u64 = std::env::var("LOOP_BENCH_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(30);
    let priority = CellConfig::default().executor.realtime_priority;
    println!(
        "control loop wake-up lateness, {seconds} s per rate and variant; logging = rerun logger thread writing an .rrd at {} Hz",
        CellConfig::default().logging.state_rate_hz
    );
    println!(
        "{:<10} {:<12} {:>9} {:>9} {:>10}  details",
        "rate", "who", "p50 µs", "p99 µs", "max µs"
    );
    for rate in [250.0, 1000.0] {
        let ours = run_loop(rate, seconds, false);
        let logged = run_loop(rate, seconds, true);
        for (who, f) in [("executor", &ours), ("+ logging", &logged)] {
            println!(
                "{:<10} {:<12} {:>9.0} {:>9.0} {:>10.0}  {}",
                if who == "executor" {
                    format!("{rate} Hz")
                } else {
                    String::new()
                },
                who,
                f.p50_us,
                f.p99_us,
                f.max_us,
                f.extra
            );
        }
        print_ratio(&logged, &ours, "with logging / without");
        match run_cyclictest(rate, seconds, priority) {
            Some(c) => {
                println!(
                    "{:<10} {:<12} {:>9.0} {:>9.0} {:>10.0}  {}",
                    "", "cyclictest", c.p50_us, c.p99_us, c.max_us, c.extra
                );
                print_ratio(&ours, &c, "executor / cyclictest");
            }
            None => println!(
                "{:<10} cyclictest not available (apt-get install rt-tests): no baseline",
                ""
            ),
        }
    }
}
