//! How a launched process knows its launcher is gone.
//!
//! `cell run` starts each child with a parent-death signal (SIGTERM when the launcher
//! dies, set between fork and exec) and with [`LAUNCHER_PID_ENV`] naming itself. The
//! signal ends a child at once; [`LauncherWatch`] is the second line for when it cannot
//! arrive (the launcher died before the child set it up, or the child was re-parented):
//! the child's service loop asks it every pass and ends when the launcher is not its
//! parent any more.

/// The environment variable in which `cell run` passes its pid to its children.
pub const LAUNCHER_PID_ENV: &str = "CELL_LAUNCHER_PID";

/// The launcher a child was started by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LauncherWatch {
    pid: i32,
}

impl LauncherWatch {
    /// The launcher named by [`LAUNCHER_PID_ENV`], if this process was launched.
    pub fn from_env() -> Option<Self> {
        let pid = std::env::var(LAUNCHER_PID_ENV).ok()?.parse().ok()?;
        Some(Self { pid })
    }

    pub fn pid(&self) -> i32 {
        self.pid
    }

    /// True once the launcher is no longer this process's parent (it died, and the
    /// process was handed to init or a subreaper).
    pub fn launcher_gone(&self) -> bool {
        // SAFETY: getppid has no arguments and cannot fail.
        unsafe { libc::getppid() != self.pid }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_test_runner_is_a_live_parent() {
        // SAFETY: as above.
        let parent = unsafe { libc::getppid() };
        assert!(!LauncherWatch { pid: parent }.launcher_gone());
        assert!(LauncherWatch { pid: parent + 1 }.launcher_gone());
    }
}
