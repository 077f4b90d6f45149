//! What the soak measures of the host: each process's resident memory over its life
//! (read from /proc once a second), and the iceoryx2 files in shared memory.

use std::collections::BTreeSet;
use std::path::Path;
use std::time::{Duration, Instant};

use crate::launcher::children::Supervised;

/// Only processes that lived this long are held to the growth bound.
pub const RSS_CHECKED_LIFE: Duration = Duration::from_secs(60);

/// One process's resident memory over its life.
#[derive(Debug, Clone)]
pub struct ProcessMemory {
    pub label: String,
    pub pid: u32,
    /// Seconds it was watched.
    pub life_s: f64,
    /// Samples (s since it was first seen, KiB).
    samples: Vec<(f64, u64)>,
}

impl ProcessMemory {
    /// A process seen at (s since first seen, KiB) samples, in time order.
    pub fn from_samples(label: &str, pid: u32, samples: Vec<(f64, u64)>) -> Self {
        Self {
            label: label.to_string(),
            pid,
            life_s: samples.last().map_or(0.0, |(at, _)| *at),
            samples,
        }
    }

    fn at_fraction(&self, fraction: f64) -> u64 {
        let t = self.life_s * fraction;
        self.samples
            .iter()
            .find(|(at, _)| *at >= t)
            .or(self.samples.last())
            .map_or(0, |(_, kib)| *kib)
    }

    pub fn start_kib(&self) -> u64 {
        self.samples.first().map_or(0, |(_, kib)| *kib)
    }

    pub fn end_kib(&self) -> u64 {
        self.samples.last().map_or(0, |(_, kib)| *kib)
    }

    /// Growth from a quarter of its life to its end (KiB, 0 when it shrank).
    pub fn growth_kib(&self) -> u64 {
        self.end_kib().saturating_sub(self.at_fraction(0.25))
    }

    /// Lived long enough to be held to the growth bound.
    pub fn checked(&self) -> bool {
        self.life_s >= RSS_CHECKED_LIFE.as_secs_f64()
    }

    pub fn line(&self) -> String {
        let mib = |kib: u64| kib as f64 / 1024.0;
        format!(
            "{:<16} pid {:>7}  {:>6.1} / {:>6.1} / {:>6.1} over {:>5.0} s{}",
            self.label,
            self.pid,
            mib(self.start_kib()),
            mib(self.at_fraction(0.25)),
            mib(self.end_kib()),
            self.life_s,
            if self.checked() {
                ""
            } else {
                " (too short to check)"
            }
        )
    }
}

/// Samples the launcher and its children once a second.
pub struct MemoryWatch {
    last: Option<Instant>,
    processes: Vec<(Instant, ProcessMemory)>,
}

const EVERY: Duration = Duration::from_secs(1);

impl MemoryWatch {
    pub fn new() -> Self {
        Self {
            last: None,
            processes: Vec::new(),
        }
    }

    pub fn sample(&mut self, children: &[Supervised]) {
        let now = Instant::now();
        if self.last.is_some_and(|last| now - last < EVERY) {
            return;
        }
        self.last = Some(now);
        let launcher = ("launcher".to_string(), std::process::id());
        let all =
            std::iter::once(launcher).chain(children.iter().map(|c| (c.label.clone(), c.pid())));
        for (label, pid) in all {
            let Some(kib) = resident_kib(pid) else {
                continue;
            };
            let index = match self.processes.iter().position(|(_, p)| p.pid == pid) {
                Some(i) => i,
                None => {
                    self.processes
                        .push((now, ProcessMemory::from_samples(&label, pid, Vec::new())));
                    self.processes.len() - 1
                }
            };
            let (first_seen, p) = &mut self.processes[index];
            let at = (now - *first_seen).as_secs_f64();
            p.life_s = at;
            p.samples.push((at, kib));
        }
    }

    /// Per role, its longest-lived process; the launcher first.
    pub fn finish(self) -> Vec<ProcessMemory> {
        let mut longest: Vec<ProcessMemory> = Vec::new();
        for (_, p) in self.processes {
            match longest.iter_mut().find(|l| l.label == p.label) {
                Some(l) if l.life_s < p.life_s => *l = p,
                Some(_) => {}
                None => longest.push(p),
            }
        }
        longest
    }
}

/// VmRSS of `pid` (KiB), None when it is gone.
fn resident_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// Every file under /dev/shm and /tmp/iceoryx2.
pub fn ipc_files() -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for dir in ["/dev/shm", "/tmp/iceoryx2"] {
        walk(Path::new(dir), &mut out);
    }
    out
}

fn walk(dir: &Path, out: &mut BTreeSet<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            walk(&path, out);
        } else {
            out.insert(path.display().to_string());
        }
    }
}
