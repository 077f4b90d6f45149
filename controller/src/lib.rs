//! The cell's motion side: the executor process, its robot drivers and the `cell` launcher.
//!
//! - [`driver`]: the `RobotDriver` trait and the simulated IRB140 + 2F-85.
//! - [`executor`]: the control logic: queue, interpolation, stop/hold/resume/reset, faults.
//! - [`trajectory`]: segment validation and cubic Hermite interpolation.
//! - [`launcher`]: `cell run`: children, tasks, supervision, summary.
//! - [`logging`]: the control thread's non-blocking tap and the rerun logger thread.
//! - [`clock`]: the control thread's monotonic clock.
//! - [`cli`]: what the `cell` subcommands compute (`cell config check`, `cell config default`).

pub mod cli;
pub mod clock;
pub mod driver;
pub mod executor;
pub mod launcher;
pub mod logging;
pub mod trajectory;
