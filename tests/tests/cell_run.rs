//! `cell run` as a user runs it: task files, two arms, a planner killed mid-run.

use std::process::Command;

use cell_tests::unique_root;

#[test]
fn a_task_file_with_an_unknown_arm_is_refused() {
    let dir = std::env::temp_dir().join(format!("cell-run-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let tasks = dir.join("tasks.toml");
    std::fs::write(&tasks, "[[task]]\nname = \"x\"\narm = \"left\"\nobject = \"l\"\nfrom = [0.4, 0.0, 0.0, 0]\nto = [0.5, 0.0, 0.0, 1]\n").unwrap();
    let out = cell_tests::cell_command("cell")
        .args(["run", "--tasks", tasks.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("task `x` names arm `left`"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn seventy_tasks_are_accepted_and_summarised() {
    // More tasks than the plan service's 64 open requests: the launcher keeps its own
    // queue. 68 start beyond the arm's reach and fail at once; two run for real.
    let mut tasks: Vec<String> = (0..68)
        .map(|i| {
            format!(
                "[[task]]\nname = \"far {i}\"\nobject = \"l\"\nfrom = [0.9, 0.55, 0.0, 0]\nto = [0.92, 0.5, 0.0, 1]\n"
            )
        })
        .collect();
    tasks.insert(
        30,
        "[[task]]\nname = \"L\"\nobject = \"l\"\nfrom = [0.6, -0.3, 0.3, 0]\nto = [0.65, -0.1, 1.2, 2]\n".into(),
    );
    tasks.push(
        "[[task]]\nname = \"cross\"\nobject = \"cross\"\nfrom = [0.35, -0.3, 0.0, 0]\nto = [0.3, -0.05, 0.8, 3]\n".into(),
    );
    let file = cell_tests::scratch_dir("seventy").join("tasks.toml");
    std::fs::write(&file, tasks.join("\n")).unwrap();
    let out = cell_tests::cell_command("cell")
        .args(["run", "--no-log", "--tasks", file.to_str().unwrap()])
        .args(["--root", &unique_root("seventy")])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("2 of 70 tasks succeeded"),
        "{stdout}\n{stderr}"
    );
    assert_eq!(
        stdout.matches("failed: StartUnreachable").count(),
        68,
        "{stdout}"
    );
    assert_eq!(stdout.matches("submitted  ").count(), 70, "{stdout}");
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
    let out = cell_tests::cell_command("cell")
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

#[test]
fn a_planner_killed_inside_cell_run_is_restarted_and_later_tasks_complete() {
    let root = unique_root("cell-run-kill");
    let (mut run, rx) = cell_tests::spawn_with_lines(
        cell_tests::cell_command("cell")
            .args(["run", "--root", &root])
            .stderr(std::process::Stdio::piped()),
    );
    let mut lines = Vec::new();
    // Wait until the first task executes, then kill -9 its planner.
    loop {
        let line = rx
            .recv_timeout(std::time::Duration::from_secs(60))
            .expect("cell run output");
        let executing = line.starts_with("executing  lid flip");
        lines.push(line);
        if executing {
            break;
        }
    }
    let pgrep = Command::new("pgrep")
        .args(["-f", &format!("planner serve --root {root}")])
        .output()
        .unwrap();
    let pid = String::from_utf8_lossy(&pgrep.stdout).trim().to_string();
    assert!(!pid.is_empty(), "planner child not found");
    assert!(
        Command::new("kill")
            .args(["-KILL", &pid])
            .status()
            .unwrap()
            .success()
    );
    let exit = run.wait().unwrap();
    lines.extend(cell_tests::remaining_lines(
        &rx,
        std::time::Duration::from_secs(10),
    ));
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut run.stderr.take().unwrap(), &mut stderr).unwrap();
    let out = lines.join("\n");
    assert!(
        !exit.success(),
        "a task was aborted, so cell run must fail\n{out}"
    );
    assert!(
        stderr.contains("planner (pid") && stderr.contains("was killed by signal 9"),
        "{stderr}"
    );
    assert!(stderr.contains("planner restarted"), "{stderr}");
    assert!(out.contains("2 of 3 tasks succeeded"), "{out}\n{stderr}");
    let summary_line = out
        .lines()
        .find(|l| l.starts_with("lid flip on the pin") && l.contains("aborted"))
        .unwrap_or_default();
    assert!(!summary_line.is_empty(), "{out}");
}

#[test]
fn a_request_planned_longer_than_the_plan_timeout_fails_plan_timeout() {
    let cell = cell_tests::cell_file(
        "plan-timeout",
        &[("plan_timeout_s = 10.0", "plan_timeout_s = 0.001")],
    );
    let root = unique_root("plan-timeout");
    let (mut run, lines) = cell_tests::cell_run_logged(&cell, &root);
    let out: Vec<String> = lines.iter().collect();
    run.wait().unwrap();
    let text = out.join("\n");
    assert!(
        text.contains("planning took longer than planner.plan_timeout_s (0.001 s)"),
        "{text}"
    );
    for task in ["lid flip on the pin", "L reorientation", "cross relocation"] {
        let row = cell_tests::summary_row(&out, task);
        assert!(row.ends_with("PlanTimeout"), "{row}\n{text}");
    }
}

/// The number just before `suffix`: "…, 12.5 s of motion" → 12.5.
fn seconds_before(text: &str, suffix: &str) -> Option<f64> {
    let end = text.find(suffix)?;
    text[..end].rsplit(' ').next()?.parse().ok()
}

#[test]
fn with_three_alternatives_each_task_runs_the_cheapest_and_says_what_it_beat() {
    let cell = cell_tests::cell_file(
        "alternatives",
        &[("alternatives = 1 ", "alternatives = 3 ")],
    );
    let root = unique_root("alternatives");
    let (mut run, lines) = cell_tests::cell_run_logged(&cell, &root);
    let out: Vec<String> = lines.iter().collect();
    let exit = run.wait().unwrap();
    let text = out.join("\n");
    assert!(exit.success(), "{text}");
    let planned: Vec<&String> = out.iter().filter(|l| l.starts_with("planned ")).collect();
    assert_eq!(planned.len(), 3, "{text}");
    let mut compared = 0;
    for line in planned {
        let chosen = seconds_before(line, " s of motion").expect("the chosen plan's cost");
        let Some(at) = line.find("(runners-up ") else {
            continue;
        };
        compared += 1;
        assert!(line.contains("the cheapest of "), "{line}");
        let others: Vec<f64> = line[at + "(runners-up ".len()..]
            .trim_end_matches(')')
            .split(", ")
            .map(|c| {
                c.trim_end_matches(" s")
                    .parse()
                    .expect("a runner-up's cost")
            })
            .collect();
        assert!(!others.is_empty(), "{line}");
        // The launcher prints the chosen cost to 0.1 s, the runners-up to 0.01 s.
        for other in others {
            assert!(
                chosen <= other + 0.05,
                "chose {chosen} s over {other} s: {line}"
            );
        }
    }
    // The default tasks each have more than one way; at least two show the comparison.
    assert!(compared >= 2, "{text}");
    assert!(text.contains("3 of 3 tasks succeeded"), "{text}");
}
