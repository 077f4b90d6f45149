//! The signals gripper-sim takes: SIGTERM and SIGINT stop it, SIGUSR1 raises the fault
//! `--fault` names.

use std::sync::atomic::{AtomicBool, Ordering};

pub static STOP: AtomicBool = AtomicBool::new(false);
pub static FAULT_SIGNALLED: AtomicBool = AtomicBool::new(false);

extern "C" fn request_stop(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

extern "C" fn request_fault(_: libc::c_int) {
    FAULT_SIGNALLED.store(true, Ordering::Relaxed);
}

/// Installs the handlers.
pub fn install() {
    // SAFETY: installing a handler that only stores to an atomic.
    unsafe {
        libc::signal(
            libc::SIGTERM,
            request_stop as *const () as libc::sighandler_t,
        );
        libc::signal(
            libc::SIGINT,
            request_stop as *const () as libc::sighandler_t,
        );
        libc::signal(
            libc::SIGUSR1,
            request_fault as *const () as libc::sighandler_t,
        );
    }
}
