//! The cell's motion side: the executor process, its robot drivers and the `cell` launcher.
//!
//! - [`cli`]: what the `cell` subcommands compute (`cell config check`, `cell config default`).
pub mod cli;
