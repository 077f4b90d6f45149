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

/// Path of a workspace binary next to the running test executable (`target/<profile>/`).
/// `cargo test --workspace` builds every package's binaries before running tests.
pub fn workspace_binary(name: &str) -> std::path::PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> → target/<profile>/<name>
    let dir = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("target directory");
    let path = dir.join(name);
    assert!(
        path.exists(),
        "{} is not built; run the tests with `cargo test --workspace`",
        path.display()
    );
    path
}
