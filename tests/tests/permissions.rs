//! Who on the cell's host can command an arm: the user the cell runs as. iceoryx2's files
//! (`/tmp/iceoryx2`, mode 0750, and its segments in `/dev/shm`, 0600, but for the global
//! management segment's node counter, 0666 by iceoryx2's design) belong to that user,
//! so another user's `cell` command cannot reach them; it says so, naming the owner,
//! instead of hanging or failing with iceoryx2's bare "InternalError".
//!
//! Needs root (CI runs as root) to run a command as another user (`runuser -u nobody`).

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::process::Command;
use std::time::{Duration, Instant};

use cell_tests::workspace_binary;

fn mode(path: &std::path::Path) -> u32 {
    std::fs::metadata(path).expect("stat").permissions().mode() & 0o777
}

#[test]
fn another_user_is_told_whose_cell_it_is() {
    let me = std::fs::metadata("/proc/self").expect("/proc/self").uid();
    assert_eq!(
        me, 0,
        "this test runs a command as another user and needs root"
    );
    // A node of ours: the service files exist, as while a cell runs.
    let _node = cell_ipc::services::create_node("permissions-test").expect("a node");
    let files = std::path::Path::new(cell_ipc::services::SERVICE_FILES);
    assert_eq!(std::fs::metadata(files).unwrap().uid(), 0);
    assert_eq!(
        mode(files) & 0o007,
        0,
        "{} is open to others",
        files.display()
    );
    let segments: Vec<_> = std::fs::read_dir("/dev/shm")
        .expect("/dev/shm")
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with("iox2_"))
        .collect();
    assert!(!segments.is_empty());
    for segment in &segments {
        let name = segment.file_name().to_string_lossy().into_owned();
        // iceoryx2's global management segment is shared by every user's nodes on
        // purpose (0666): it holds a node counter, nothing that reaches an arm.
        if name.ends_with(".global_mgmt") {
            continue;
        }
        assert_eq!(mode(&segment.path()) & 0o077, 0, "{name}");
    }

    let cell = workspace_binary("cell");
    for args in [
        &["status"][..],
        &["stop", "arm1"][..],
        &["resume", "arm1"][..],
    ] {
        let started = Instant::now();
        let out = Command::new("runuser")
            .args(["-u", "nobody", "--"])
            .arg(&cell)
            .args(args)
            .output()
            .expect("runuser (util-linux)");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("permission denied") && stderr.contains("belong to user `root`"),
            "{args:?}: {stderr}"
        );
        assert!(stderr.contains("runs as `nobody`"), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(started.elapsed() < Duration::from_secs(20), "{args:?} hung");
    }
}
