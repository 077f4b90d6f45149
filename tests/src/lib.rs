//! Helpers for the cross-process tests: sample messages both sides build identically, and
//! unique service roots so tests never meet each other or a running cell.

pub mod samples;

use std::time::{SystemTime, UNIX_EPOCH};

/// A service root no other test run uses.
pub fn unique_root(test: &str) -> String {
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!("test-{test}-{}-{nanos}", std::process::id())
}
