//! Control loop timing: wake-up lateness of the executor's loop at 250 Hz and 1 kHz,
//! without and with rerun logging (the real logger thread writing an .rrd file at the
//! default state rate), against cyclictest (Debian rt-tests) measuring the platform at the
//! same rate and priority in the same run. The executor runs as its binary does: control
//! thread, state publisher and IPC server thread. This machine is shared and noisy, so
//! the three alternate in rounds and each one's histograms are merged over the rounds.
//! Run with `cargo bench -p cell-controller --bench loop_timing`; LOOP_BENCH_SECONDS sets
//! the seconds per round and variant (default 5), LOOP_BENCH_ROUNDS the rounds (default 6).
//! "deep idle" is the executor with `executor.low_latency_idle = false`: the CPUs may
//! sleep deeply between ticks, as they did before the executor requested otherwise.

use std::process::Command;
use std::sync::atomic::Ordering;
use std::time::Duration;

use cell_config::CellConfig;
use cell_controller::executor::control_loop::{
    self, Channels, LatenessHistogram, LoopReport, LoopSettings,
};
use cell_controller::executor::server::ExecutorServer;
use cell_controller::executor::setup::{self, simulated_arm};
use cell_controller::logging;
use cell_ipc::ServiceNames;
use cell_ipc::services::create_node;
use cell_recording::{LogOverrides, LogSettings, LogSink};
use cell_robot::{GripperModel, RobotModel};
use nalgebra::Isometry3;

struct Figures {
    p50_us: f64,
    p99_us: f64,
    max_us: f64,
    extra: String,
}

/// One variant's merged rounds.
#[derive(Default)]
struct Merged {
    lateness: LatenessHistogram,
    ticks: u64,
    overruns: u64,
    max_work_s: f64,
    logged: u64,
    dropped: u64,
    realtime: bool,
}

impl Merged {
    fn add(&mut self, report: &LoopReport) {
        self.lateness.merge(&report.lateness);
        self.ticks += report.ticks;
        self.overruns += report.overruns;
        self.max_work_s = self.max_work_s.max(report.max_work_s);
        self.logged += report.log_samples;
        self.dropped += report.log_dropped;
        self.realtime = report.realtime;
    }

    fn figures(&self) -> Figures {
        let us = |v: Option<f64>| v.unwrap_or(f64::NAN) * 1e6;
        Figures {
            p50_us: us(self.lateness.quantile(0.5)),
            p99_us: us(self.lateness.quantile(0.99)),
            max_us: us(self.lateness.max()),
            extra: format!(
                "{} ticks, {} overruns, longest tick {:.0} µs, {} logged, {} dropped, {}",
                self.ticks,
                self.overruns,
                self.max_work_s * 1e6,
                self.logged,
                self.dropped,
                if self.realtime {
                    "SCHED_FIFO"
                } else {
                    "no real-time priority"
                }
            ),
        }
    }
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

/// The executor's threads as its binary runs them, for `seconds`.
fn run_loop(rate_hz: f64, seconds: f64, logging: bool, low_latency_idle: bool) -> LoopReport {
    let config = CellConfig::default();
    let robot = RobotModel::builtin().expect("robot");
    let (tap, logger) = match logging {
        true => {
            let l = start_logging(&config, &robot, rate_hz);
            (Some(l.tap), Some(l.thread))
        }
        false => (None, None),
    };
    let gripper = GripperModel::new(config.gripper.clone());
    let limits = setup::motion_limits(&config, &robot, &gripper, &Isometry3::identity());
    let (executor, driver) =
        simulated_arm(&config, robot, Isometry3::identity()).expect("simulated arm");
    let channels = Channels::new(setup::channel_sizes());
    let names = ServiceNames::new(&format!("bench-{}", std::process::id()));
    let server = {
        let (channels, names) = (channels.clone(), names.clone());
        std::thread::spawn(move || {
            let node = create_node("bench-server").expect("node");
            let mut server = ExecutorServer::new(&node, &names, "bench", channels.clone(), limits)
                .expect("server");
            while !channels.stop.load(Ordering::Relaxed) {
                let wait = server.step().expect("serve");
                std::thread::sleep(wait.min(Duration::from_millis(20)));
            }
        })
    };
    let loop_settings = LoopSettings {
        rate_hz,
        realtime_priority: config.executor.realtime_priority,
        cpu: -1,
        low_latency_idle,
        names,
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
    std::thread::sleep(Duration::from_secs_f64(seconds));
    channels.stop.store(true, Ordering::Relaxed);
    let report = control_loop::join(handle).expect("loop");
    server.join().expect("server thread");
    if let Some(logger) = logger {
        logger.join().expect("logger");
    }
    report
}

/// cyclictest at the same rate and priority, histogram mode, into `into`; false when it
/// is not installed or printed nothing.
fn run_cyclictest(rate_hz: f64, seconds: f64, priority: u32, into: &mut LatenessHistogram) -> bool {
    let interval_us = (1e6 / rate_hz).round() as u64;
    let Ok(out) = Command::new("cyclictest")
        .args([
            "-m",
            "-q",
            "-p",
            &priority.to_string(),
            "-i",
            &interval_us.to_string(),
            "-D",
            &format!("{}s", seconds.round().max(1.0)),
            "-h",
            "50000",
        ])
        .output()
    else {
        return false;
    };
    let text = String::from_utf8_lossy(&out.stdout);
    let mut total = 0;
    for line in text.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if let [us, count] = fields[..]
            && let (Ok(us), Ok(count)) = (us.parse::<u64>(), count.parse::<u64>())
        {
            into.add(us, count);
            total += count;
        }
    }
    total > 0
}

fn histogram_figures(h: &LatenessHistogram) -> Figures {
    let us = |v: Option<f64>| v.unwrap_or(f64::NAN) * 1e6;
    Figures {
        p50_us: us(h.quantile(0.5)),
        p99_us: us(h.quantile(0.99)),
        max_us: us(h.max()),
        extra: format!("{} samples", h.count()),
    }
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
    let env = |name: &str, default: f64| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let seconds = env("LOOP_BENCH_SECONDS", 5.0);
    let rounds = env("LOOP_BENCH_ROUNDS", 6.0) as usize;
    let priority = CellConfig::default().executor.realtime_priority;
    println!(
        "control loop wake-up lateness, {rounds} rounds of {seconds} s per rate and variant, alternating; logging = rerun logger thread writing an .rrd at {} Hz",
        CellConfig::default().logging.state_rate_hz
    );
    println!(
        "{:<10} {:<12} {:>9} {:>9} {:>10}  details",
        "rate", "who", "p50 µs", "p99 µs", "max µs"
    );
    for rate in [250.0, 1000.0] {
        let (mut plain, mut logged) = (Merged::default(), Merged::default());
        let mut deep_idle = Merged::default();
        let mut cyclic = LatenessHistogram::default();
        let mut have_cyclictest = true;
        for _ in 0..rounds {
            plain.add(&run_loop(rate, seconds, false, true));
            logged.add(&run_loop(rate, seconds, true, true));
            deep_idle.add(&run_loop(rate, seconds, false, false));
            have_cyclictest &= run_cyclictest(rate, seconds, priority, &mut cyclic);
        }
        let (ours, with_log, idle) = (plain.figures(), logged.figures(), deep_idle.figures());
        for (who, f) in [
            ("executor", &ours),
            ("+ logging", &with_log),
            ("deep idle", &idle),
        ] {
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
        print_ratio(&with_log, &ours, "with logging / without");
        print_ratio(&idle, &ours, "without low_latency_idle / with");
        if have_cyclictest {
            let c = histogram_figures(&cyclic);
            println!(
                "{:<10} {:<12} {:>9.0} {:>9.0} {:>10.0}  {}",
                "", "cyclictest", c.p50_us, c.p99_us, c.max_us, c.extra
            );
            print_ratio(&ours, &c, "executor / cyclictest");
        } else {
            println!(
                "{:<10} cyclictest not available (apt-get install rt-tests): no baseline",
                ""
            );
        }
    }
}
