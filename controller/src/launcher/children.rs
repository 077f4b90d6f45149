//! Child processes of the launcher: spawned in their own process group (so a terminal's
//! Ctrl-C reaches only the launcher, which stops the arms first), ready when they say so
//! on stderr, restarted when they die.

use std::io::{BufRead, BufReader};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};

/// Arguments that change with each run of a child: given the number of restarts so far.
pub type RunArgs = Box<dyn Fn(u32) -> Vec<String>>;

/// One supervised child.
pub struct Supervised {
    pub label: String,
    program: PathBuf,
    args: Vec<String>,
    run_args: RunArgs,
    ready_marker: &'static str,
    /// How long a start may take; None: as long as it takes.
    ready_within: Option<Duration>,
    child: Child,
    lines: Receiver<String>,
    pub restarts: u32,
}

/// The directory of the running binary, where the sibling binaries are.
pub fn sibling(name: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the cell binary")?;
    let path = exe
        .parent()
        .map(|d| d.join(name))
        .unwrap_or_else(|| PathBuf::from(name));
    if !path.exists() {
        bail!(
            "{} not found; build all binaries with `cargo build --release --workspace`",
            path.display()
        );
    }
    Ok(path)
}

fn start(
    program: &Path,
    args: &[String],
    label: &str,
) -> anyhow::Result<(Child, Receiver<String>)> {
    let launcher = std::process::id() as libc::pid_t;
    let mut command = Command::new(program);
    command
        .args(args)
        .env(
            cell_ipc::supervision::LAUNCHER_PID_ENV,
            launcher.to_string(),
        )
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0);
    // SAFETY: between fork and exec only async-signal-safe calls (prctl, getppid).
    unsafe {
        command.pre_exec(move || {
            // SIGTERM when the launcher's thread that spawned us dies (it is the main
            // thread: children are started and restarted from the supervision loop).
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher may have died before the line above: then no signal comes.
            if libc::getppid() != launcher {
                return Err(std::io::Error::other("the launcher is gone"));
            }
            Ok(())
        });
    }
    let mut child = command
        .spawn()
        .with_context(|| format!("starting {label} ({})", program.display()))?;
    let stderr = child.stderr.take().context("child stderr")?;
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    Ok((child, rx))
}

/// How a child ended, in words.
pub fn describe(status: ExitStatus) -> String {
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exited with status {code}"),
        (None, Some(signal)) => format!("was killed by signal {signal}"),
        _ => "ended".to_string(),
    }
}

impl Supervised {
    /// Starts `program` with `args` and `run_args(0)`, and waits until a stderr line
    /// contains `ready_marker` (for `ready_within` at most, when given).
    pub fn spawn(
        label: &str,
        program: PathBuf,
        args: Vec<String>,
        run_args: RunArgs,
        ready_marker: &'static str,
        ready_within: Option<Duration>,
    ) -> anyhow::Result<Self> {
        let all: Vec<String> = args.iter().cloned().chain(run_args(0)).collect();
        let (child, lines) = start(&program, &all, label)?;
        let mut s = Self {
            label: label.to_string(),
            program,
            args,
            run_args,
            ready_marker,
            ready_within,
            child,
            lines,
            restarts: 0,
        };
        s.wait_ready()?;
        Ok(s)
    }

    fn wait_ready(&mut self) -> anyhow::Result<()> {
        let deadline = self.ready_within.map(|d| Instant::now() + d);
        while deadline.is_none_or(|d| Instant::now() < d) {
            match self.lines.recv_timeout(Duration::from_millis(100)) {
                Ok(line) => {
                    let ready = line.contains(self.ready_marker);
                    eprintln!("[{}] {line}", self.label);
                    if ready {
                        return Ok(());
                    }
                }
                Err(_) => {
                    if let Some(status) = self.child.try_wait()? {
                        bail!("{} {} before it was ready", self.label, describe(status));
                    }
                }
            }
        }
        bail!(
            "{} did not become ready within {} s",
            self.label,
            self.ready_within.map_or(0, |d| d.as_secs())
        )
    }

    /// Forwards what the child printed.
    pub fn pump(&self) {
        while let Ok(line) = self.lines.try_recv() {
            eprintln!("[{}] {line}", self.label);
        }
    }

    /// `Some(how)` when the child has died.
    pub fn died(&mut self) -> Option<String> {
        match self.child.try_wait() {
            Ok(Some(status)) => Some(describe(status)),
            _ => None,
        }
    }

    /// Starts the child again (with `run_args` of the next run and `extra` for this run
    /// only) and waits until it is ready.
    pub fn restart(&mut self, extra: &[String]) -> anyhow::Result<()> {
        let all: Vec<String> = self
            .args
            .iter()
            .cloned()
            .chain((self.run_args)(self.restarts + 1))
            .chain(extra.iter().cloned())
            .collect();
        let (child, lines) = start(&self.program, &all, &self.label)?;
        self.child = child;
        self.lines = lines;
        self.restarts += 1;
        self.wait_ready()
    }

    /// Asks the child to end (SIGTERM) and waits up to 5 s before killing it.
    pub fn terminate(&mut self) -> Option<ExitStatus> {
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(Some(status)) = self.child.try_wait() {
                self.pump();
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        self.child.wait().ok()
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }
}
