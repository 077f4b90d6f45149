//! The `cell` command's subcommands as library functions, so tests can call them directly.

pub mod certs;
pub mod config;
pub mod operator;
pub mod status;
pub mod submit;
