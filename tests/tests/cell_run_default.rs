//! The default `cell run`: every task completes with the part at its goal, nothing is
//! left in shared memory, and a second run right after works too. Alone in its test
//! binary, so no other test's processes touch shared memory meanwhile.

use std::collections::BTreeSet;

use cell_tests::unique_root;

fn shm_entries() -> BTreeSet<String> {
    ["/dev/shm", "/tmp/iceoryx2/nodes", "/tmp/iceoryx2/services"]
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flat_map(|entries| entries.flatten().map(|e| e.path().display().to_string()))
        .collect()
}

#[test]
fn the_default_run_completes_every_task_twice_and_cleans_up() {
    for round in 0..2 {
        let before = shm_entries();
        let out = cell_tests::cell_command("cell")
            .args(["run", "--root", &unique_root("cell-run")])
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "round {round}: {stdout}\n{stderr}");
        assert!(stdout.contains("3 of 3 tasks succeeded"), "{stdout}");
        assert!(stdout.contains("lid flip on the pin"), "{stdout}");
        for line in stdout
            .lines()
            .filter(|l| l.ends_with("done") && l.contains(" mm "))
        {
            // Pose error column: "<mm> mm <deg>°", both under 1.
            let mm: f64 = line
                .split(" mm ")
                .next()
                .and_then(|s| s.split_whitespace().last())
                .unwrap()
                .parse()
                .unwrap();
            assert!(mm < 1.0, "{line}");
        }
        let leaked: Vec<String> = shm_entries()
            .difference(&before)
            .filter(|e| !e.ends_with("global_mgmt"))
            .cloned()
            .collect();
        assert!(leaked.is_empty(), "round {round} left behind {leaked:?}");
    }
}
