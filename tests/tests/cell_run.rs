//! `cell run` as a user runs it: every default task completes with the part at its goal,
//! nothing is left in shared memory, and a second run right after works too.

use std::collections::BTreeSet;
use std::process::Command;

use cell_tests::{unique_root, workspace_binary};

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
        let out = Command::new(workspace_binary("cell"))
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

#[test]
fn a_task_file_with_an_unknown_arm_is_refused() {
    let dir = std::env::temp_dir().join(format!("cell-run-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let tasks = dir.join("tasks.toml");
    std::fs::write(&tasks, "[[task]]\nname = \"x\"\narm = \"left\"\nobject = \"l\"\nfrom = [0.4, 0.0, 0.0, 0]\nto = [0.5, 0.0, 0.0, 1]\n").unwrap();
    let out = Command::new(workspace_binary("cell"))
        .args(["run", "--tasks", tasks.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("task `x` names arm `left`"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn two_arms_run_their_tasks_in_one_cell() {
    let dir = std::env::temp_dir().join(format!("cell-two-arms-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cell = dir.join("cell.toml");
    // A second IRB140 1 m to the left of the first, on a table long enough for both.
    std::fs::write(
        &cell,
        "[table]\ny_range_m = [-0.6, 1.6]\n\n[[arm]]\nname = \"left\"\nbase_position_m = [0.0, 1.0, 0.0]\n\n[[arm]]\nname = \"right\"\n",
    )
    .unwrap();
    let tasks = dir.join("tasks.toml");
    std::fs::write(
        &tasks,
        "[[task]]\nname = \"right L\"\narm = \"right\"\nobject = \"l\"\nfrom = [0.4, -0.15, 0.3, 0]\nto = [0.55, 0.0, 1.2, 2]\n\n\
         [[task]]\nname = \"left L\"\narm = \"left\"\nobject = \"l\"\nfrom = [0.4, 0.85, 0.3, 0]\nto = [0.55, 1.0, 1.2, 2]\n\n\
         [[task]]\nname = \"right cross\"\narm = \"right\"\nobject = \"cross\"\nfrom = [0.5, -0.2, 0.0, 0]\nto = [0.4, 0.1, 0.8, 3]\n\n\
         [[task]]\nname = \"left cross\"\narm = \"left\"\nobject = \"cross\"\nfrom = [0.5, 0.8, 0.0, 0]\nto = [0.4, 1.1, 0.8, 3]\n",
    )
    .unwrap();
    let out = Command::new(workspace_binary("cell"))
        .args([
            "run",
            "--config",
            cell.to_str().unwrap(),
            "--tasks",
            tasks.to_str().unwrap(),
            "--root",
            &unique_root("two-arms"),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("4 of 4 tasks succeeded"), "{stdout}");
    std::fs::remove_dir_all(&dir).unwrap();
}
