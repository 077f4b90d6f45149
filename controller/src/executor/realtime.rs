//! What the control thread asks of the kernel (SCHED_FIFO, locked memory, low CPU wake-up
//! latency, a CPU of its own) and how late its wake-ups were.

/// Wake-up lateness in 1 µs bins up to 50 ms (the last bin collects the rest). Allocated
/// once, before the loop starts.
#[derive(Debug, Clone, PartialEq)]
pub struct LatenessHistogram {
    bins: Vec<u32>,
}

impl Default for LatenessHistogram {
    fn default() -> Self {
        Self {
            bins: vec![0; 50_000],
        }
    }
}

impl LatenessHistogram {
    pub(super) fn record(&mut self, lateness_s: f64) {
        let bin = ((lateness_s.max(0.0) * 1e6) as usize).min(self.bins.len() - 1);
        self.bins[bin] = self.bins[bin].saturating_add(1);
    }

    /// Adds `count` samples of `lateness_us` (benchmarks merge runs and read cyclictest's
    /// histogram into the same bins).
    pub fn add(&mut self, lateness_us: u64, count: u64) {
        let bin = (lateness_us as usize).min(self.bins.len() - 1);
        self.bins[bin] = self.bins[bin].saturating_add(count.min(u32::MAX as u64) as u32);
    }

    /// Adds every sample of `other`.
    pub fn merge(&mut self, other: &LatenessHistogram) {
        for (a, b) in self.bins.iter_mut().zip(&other.bins) {
            *a = a.saturating_add(*b);
        }
    }

    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.bins.iter().map(|&c| c as u64).sum()
    }

    /// The `p`-quantile (0 … 1) in seconds, `None` without samples.
    pub fn quantile(&self, p: f64) -> Option<f64> {
        let total: u64 = self.bins.iter().map(|&c| c as u64).sum();
        if total == 0 {
            return None;
        }
        let target = ((total as f64) * p).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (bin, &count) in self.bins.iter().enumerate() {
            seen += count as u64;
            if seen >= target {
                return Some(bin as f64 * 1e-6);
            }
        }
        None
    }

    /// The largest recorded lateness (s).
    pub fn max(&self) -> Option<f64> {
        self.bins
            .iter()
            .rposition(|&c| c > 0)
            .map(|bin| bin as f64 * 1e-6)
    }
}

/// What real-time set-up achieved; holds the CPU latency request while the loop runs.
pub(super) struct Realtime {
    pub(super) scheduled: bool,
    /// `/dev/cpu_dma_latency` open with 0 µs written: the kernel keeps the CPUs out of
    /// deep idle states (and a VM's vCPUs polling rather than halting) while it is open.
    /// Without it a CPU woken from idle adds tens of µs to every wake-up; cyclictest
    /// requests the same by default, so the comparison is like for like.
    _cpu_latency: Option<std::fs::File>,
}

/// Asks the kernel to keep wake-up latency low; `None` (with a warning) when not permitted.
fn request_cpu_latency() -> Option<std::fs::File> {
    use std::io::Write;
    let open = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .and_then(|mut f| f.write_all(&0i32.to_ne_bytes()).map(|()| f));
    match open {
        Ok(f) => Some(f),
        Err(e) => {
            eprintln!(
                "executor: warning: cannot request low CPU wake-up latency through /dev/cpu_dma_latency ({e}); wake-ups may be later"
            );
            None
        }
    }
}

/// SCHED_FIFO at `priority` (0: none), locked memory, low CPU latency (with
/// `low_latency_idle`) and pinning to `cpu` (negative: none) when permitted; warns when not.
pub(super) fn make_realtime(priority: u32, cpu: i32, low_latency_idle: bool) -> Realtime {
    let mut ok = true;
    let mut cpu_latency = None;
    if priority > 0 {
        if low_latency_idle {
            cpu_latency = request_cpu_latency();
        }
        let param = libc::sched_param {
            sched_priority: priority as i32,
        };
        // SAFETY: plain syscalls on the calling thread with valid arguments.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if rc != 0 {
            ok = false;
            eprintln!(
                "executor: warning: SCHED_FIFO priority {} not permitted ({}); the control loop runs with normal priority and more jitter",
                priority,
                std::io::Error::last_os_error()
            );
        }
        // SAFETY: as above.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
            eprintln!(
                "executor: warning: cannot lock memory ({}); page faults may add latency",
                std::io::Error::last_os_error()
            );
        }
    }
    if cpu >= 0 {
        // SAFETY: a zeroed cpu_set_t is valid; CPU_SET writes within it.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu as usize, &mut set);
            if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
                eprintln!(
                    "executor: warning: cannot pin the control thread to CPU {}",
                    cpu
                );
            }
        }
    }
    Realtime {
        scheduled: ok,
        _cpu_latency: cpu_latency,
    }
}
