//! What one bridge process is told to do: its side, its cell's root, its arms, its
//! endpoints, the link timeout and its security (`cell-bridge`'s arguments, which `cell run` writes).

use std::time::Duration;

/// Which host this bridge runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The planner's host: the remote arms' services are served here.
    Planner,
    /// The arms' host: the local executors are reached from here.
    Arms,
}

impl Side {
    pub fn name(self) -> &'static str {
        match self {
            Side::Planner => "planner",
            Side::Arms => "arms",
        }
    }

    /// The certificate role of this side's host.
    pub fn role(self) -> cell_certs::Role {
        match self {
            Side::Planner => cell_certs::Role::Planner,
            Side::Arms => cell_certs::Role::Arms,
        }
    }
}

/// What one bridge process does.
#[derive(Debug, Clone)]
pub struct Options {
    pub side: Side,
    pub root: String,
    /// The remote arms this bridge carries.
    pub arms: Vec<String>,
    /// Zenoh endpoints to listen on and to connect to.
    pub listen: Vec<String>,
    pub connect: Vec<String>,
    pub link_timeout: Duration,
    /// How the link is secured.
    pub security: crate::security::Security,
}
