//! `cell run` as a test drives it: started on a root of its own, its lines read as they
//! come, the operator's commands sent beside it.

use std::time::{Duration, Instant};

/// `cell <args>`: exit code and what it printed (stdout, then stderr).
pub fn cell(args: &[&str]) -> (i32, String) {
    let (code, out, err) = crate::run_to_end(crate::cell_command("cell").args(args));
    (code, format!("{out}{err}"))
}

/// `cell run --no-log` of the default tasks on a root of its own, and its stdout.
pub struct Run {
    child: std::process::Child,
    lines: std::sync::mpsc::Receiver<String>,
    pub root: String,
    /// Every line read so far.
    pub out: Vec<String>,
}

impl Run {
    pub fn start(test: &str) -> Self {
        Self::start_with(test, &[])
    }

    /// `cell run --no-log` with `args` added (`--tasks FILE`, …).
    pub fn start_with(test: &str, args: &[&str]) -> Self {
        let root = crate::unique_root(test);
        let (child, lines) = crate::spawn_with_lines(
            crate::cell_command("cell")
                .args(["run", "--no-log", "--root", &root])
                .args(args)
                .stderr(std::process::Stdio::null()),
        );
        Self {
            child,
            lines,
            root,
            out: Vec::new(),
        }
    }

    /// Reads up to the first line starting with `prefix` (60 s at most): the line, and
    /// when it came.
    pub fn wait_for(&mut self, prefix: &str) -> (String, Instant) {
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(60) {
            if let Ok(line) = self.lines.recv_timeout(Duration::from_millis(20)) {
                self.out.push(line.clone());
                if line.starts_with(prefix) {
                    return (line, Instant::now());
                }
            }
        }
        panic!("no `{prefix}` in {:#?}", self.out);
    }

    /// Reads whatever comes for `how_long`.
    pub fn read_for(&mut self, how_long: Duration) {
        let start = Instant::now();
        while start.elapsed() < how_long {
            if let Ok(line) = self.lines.recv_timeout(Duration::from_millis(20)) {
                self.out.push(line);
            }
        }
    }

    /// Waits for the run to end; every line it printed.
    pub fn finish(mut self) -> Vec<String> {
        self.out.extend(self.lines.iter());
        self.child.wait().unwrap();
        self.out
    }
}

/// Every state `arm` publishes on `root` (polled faster than the loop runs, so most ticks
/// are seen), until `stop` is set.
pub fn sample_states(
    root: String,
    arm: &'static str,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> std::thread::JoinHandle<Vec<cell_ipc::JointState>> {
    std::thread::spawn(move || {
        let names = cell_ipc::ServiceNames::new(&root);
        let node = cell_ipc::services::create_node(&names.node("state-sampler")).unwrap();
        let states = cell_ipc::services::state_subscriber(&node, &names, arm).unwrap();
        let mut seen: Vec<cell_ipc::JointState> = Vec::new();
        while !stop.load(std::sync::atomic::Ordering::Relaxed) {
            if let Some(s) = states.latest().unwrap() {
                let s = *s.payload();
                if seen.last().is_none_or(|last| last.tick != s.tick) {
                    seen.push(s);
                }
            }
            std::thread::sleep(Duration::from_micros(300));
        }
        seen
    })
}
