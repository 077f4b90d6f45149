//! The monotonic clock as the control thread uses it: `timespec` values, no allocation,
//! one system call (vDSO) per reading, absolute-deadline sleeps that do not drift.

pub type Instant = libc::timespec;

pub fn now() -> Instant {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: valid pointer to a timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts
}

pub fn add_ns(ts: Instant, ns: i64) -> Instant {
    let total = ts.tv_nsec + ns;
    libc::timespec {
        tv_sec: ts.tv_sec + total.div_euclid(1_000_000_000),
        tv_nsec: total.rem_euclid(1_000_000_000) as _,
    }
}

/// `to − from` (s).
pub fn elapsed_s(from: Instant, to: Instant) -> f64 {
    (to.tv_sec - from.tv_sec) as f64 + (to.tv_nsec - from.tv_nsec) as f64 * 1e-9
}

/// `to − from` (ns).
pub fn elapsed_ns(from: Instant, to: Instant) -> i64 {
    (to.tv_sec - from.tv_sec) * 1_000_000_000 + (to.tv_nsec - from.tv_nsec)
}

/// Sleeps until the absolute monotonic time `deadline` (no drift from relative sleeps).
pub fn sleep_until(deadline: Instant) {
    loop {
        // SAFETY: valid timespec pointers; TIMER_ABSTIME with CLOCK_MONOTONIC.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &deadline,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}
