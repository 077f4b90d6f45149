//! What one bridge process is told to do: its side, its cell's root, its arms, its
//! endpoints and the link timeout (`cell-bridge`'s arguments, which `cell run` writes).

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
}
