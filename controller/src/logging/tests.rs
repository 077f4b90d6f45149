//! The logging tap: its rate limit, the transitions that bypass it, and what a full queue
//! drops; with rerun, the logger thread's recording.

use cell_ipc::{ExecutorMode, JointState, LoopTiming};

use super::LogTap;

fn state(tick: u64, period_s: f64, mode: ExecutorMode) -> JointState {
    JointState {
        tick,
        time_s: tick as f64 * period_s,
        mode: mode.code(),
        ..Default::default()
    }
}

#[test]
fn the_tap_sends_at_the_configured_rate() {
    let (mut tap, samples) = LogTap::new(10_000, 50.0);
    let mut timing = LoopTiming::default();
    // 10 s at 250 Hz.
    for tick in 0..2500 {
        tap.offer(&state(tick, 0.004, ExecutorMode::Idle), &mut timing);
    }
    let sent = samples.try_iter().count() as u64;
    assert_eq!(sent, timing.log_samples);
    assert!(
        (499..=501).contains(&sent),
        "{sent} samples for 10 s at 50 Hz"
    );
    assert_eq!(timing.log_dropped, 0);
}

#[test]
fn mode_changes_bypass_the_rate_limit() {
    let (mut tap, samples) = LogTap::new(100, 1.0);
    let mut timing = LoopTiming::default();
    tap.offer(&state(0, 0.004, ExecutorMode::Idle), &mut timing);
    tap.offer(&state(1, 0.004, ExecutorMode::Executing), &mut timing);
    tap.offer(&state(2, 0.004, ExecutorMode::Executing), &mut timing);
    tap.offer(&state(3, 0.004, ExecutorMode::Holding), &mut timing);
    let modes: Vec<u32> = samples.try_iter().map(|s| s.mode).collect();
    assert_eq!(
        modes,
        [
            ExecutorMode::Idle.code(),
            ExecutorMode::Executing.code(),
            ExecutorMode::Holding.code()
        ]
    );
}

#[test]
fn a_full_channel_drops_and_counts_instead_of_waiting() {
    let (mut tap, samples) = LogTap::new(16, 1000.0);
    let mut timing = LoopTiming::default();
    for tick in 0..100 {
        tap.offer(&state(tick, 0.004, ExecutorMode::Idle), &mut timing);
    }
    assert_eq!(timing.log_samples, 16);
    assert_eq!(timing.log_dropped, 84);
    assert_eq!(samples.try_iter().count(), 16);
}

#[cfg(feature = "rerun")]
mod slow_sink {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicU64, Ordering};
    use std::time::Duration;

    use cell_config::CellConfig;
    use cell_ipc::ServiceNames;
    use cell_robot::{GripperModel, RobotModel};
    use nalgebra::Isometry3;
    use rerun::log::{ChunkBatcherConfig, LogMsg};
    use rerun::sink::{LogSink, SinkFlushError};

    use crate::executor::control_loop::{self, Channels, LoopSettings};
    use crate::executor::setup::simulated_arm;
    use crate::logging::LogTap;
    use crate::logging::rerun_logger::{self, ArmScene};

    /// A sink that takes `delay` for every message, as a stalled disk or network would.
    struct SlowSink {
        delay: Duration,
        received: Arc<AtomicU64>,
    }

    impl LogSink for SlowSink {
        fn send(&self, _msg: LogMsg) {
            std::thread::sleep(self.delay);
            self.received.fetch_add(1, Ordering::Relaxed);
        }

        fn flush_blocking(&self, _timeout: Duration) -> Result<(), SinkFlushError> {
            Ok(())
        }

        fn default_batcher_config(&self) -> ChunkBatcherConfig {
            small_batches()
        }
    }

    /// Little buffering, so a slow sink soon makes the logger thread wait.
    fn small_batches() -> ChunkBatcherConfig {
        ChunkBatcherConfig {
            flush_tick: Duration::from_millis(1),
            flush_num_rows: 1,
            max_bytes_in_flight: 64 * 1024,
            ..ChunkBatcherConfig::DEFAULT
        }
    }

    #[test]
    fn a_slow_sink_makes_the_logger_drop_while_the_loop_keeps_its_rate() {
        let received = Arc::new(AtomicU64::new(0));
        let stream = rerun::RecordingStreamBuilder::new("slow_sink_test")
            .batcher_config(small_batches())
            .buffered()
            .expect("recording stream");
        stream.set_sink(Box::new(SlowSink {
            delay: Duration::from_millis(5),
            received: received.clone(),
        }));
        let config = CellConfig::default();
        let robot = RobotModel::builtin().expect("robot");
        let scene = ArmScene {
            arm: "slow".into(),
            robot: robot.clone(),
            gripper: GripperModel::new(config.gripper.clone()),
            base: Isometry3::identity(),
        };
        let rate_hz = 250.0;
        // Every tick is offered (the tap's rate is above the loop's); the logger needs far
        // longer per sample than a tick.
        let (tap, samples) = LogTap::new(16, 4.0 * rate_hz);
        let logger = rerun_logger::spawn(stream, scene, samples).expect("logger");
        let (executor, driver) =
            simulated_arm(&config, robot, Isometry3::identity()).expect("simulated arm");
        let channels = Channels::new(crate::executor::setup::channel_sizes());
        let settings = LoopSettings {
            rate_hz,
            realtime_priority: 0,
            cpu: -1,
            low_latency_idle: false,
            names: ServiceNames::new(&format!("slow-sink-{}", std::process::id())),
            arm: "slow".into(),
            realtime_section: None,
        };
        let seconds = 2.0;
        let handle = control_loop::spawn(
            executor,
            Box::new(driver),
            settings,
            channels.clone(),
            Some(tap),
        )
        .expect("control loop");
        std::thread::sleep(Duration::from_secs_f64(seconds));
        channels.stop.store(true, Ordering::Relaxed);
        let report = control_loop::join(handle).expect("loop report");
        // Each sample is ~20 sink messages of 5 ms: a loop that waited for its logger would
        // manage about ten ticks per second. The bound is loose for this shared machine.
        let nominal = (seconds * rate_hz) as u64;
        assert!(
            report.ticks >= nominal / 2,
            "{} ticks in {seconds} s at {rate_hz} Hz",
            report.ticks
        );
        assert!(
            report.log_dropped > report.ticks / 2,
            "{} of {} samples dropped",
            report.log_dropped,
            report.ticks
        );
        assert_eq!(report.log_samples + report.log_dropped, report.ticks);
        // The logger ends once its queue is drained; the sink saw only part of the data.
        let logged = logger.join().expect("logger thread");
        assert_eq!(logged.samples, report.log_samples);
        assert!(received.load(Ordering::Relaxed) > 0);
    }
}
