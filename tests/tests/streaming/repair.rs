//! In-flight repair across processes: a request whose third move is blocked is repaired
//! (its transfer banned, searched again from where the part rests) or its arm stops on its
//! path, through `planner serve` and through `cell run`.

use super::*;

/// The planner serving `root` with the in-flight repair tests' hook set to `block`.
fn planner_blocking(root: &str, block: &str) -> std::process::Child {
    cell_tests::cell_command("planner")
        .args(["serve", "--root", root, "--log-sink", "none"])
        .env(cell_planner::plan::BLOCK_MOVE_ENV, block)
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn a_request_whose_third_move_is_blocked_is_repaired_in_flight_or_stopped_on_its_path() {
    let root = unique_root("in-flight");
    let executor = cell_tests::cell_command("executor")
        .args(["--arm", "arm1", "--root", &root, "--log-sink", "none"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut running = Terminated(vec![executor, planner_blocking(&root, "3")]);
    let (_node, plans, state) = client_of(&root, "in-flight-test");

    // The third move (in the order the planner hands them out) is reported blocked once,
    // after the first went to the executor: the planner bans its transfer, searches again
    // from where the part rests, and streams the new motion on from where the first move
    // ends. The executor accepts every segment (each continues the one before) and the
    // task ends at its goal.
    let pending = plans
        .send(&cell_tests::l_request(1, "l", 0.4, -0.15))
        .unwrap();
    let mut planned = None;
    let last = events_to_the_end_with(&pending, |e| {
        if let Some(e) = e.filter(|e| e.validate().unwrap().0 == PlanEventKind::Planned) {
            planned = Some(e.text.to_display().to_string());
        }
    });
    let (kind, _) = last.validate().unwrap();
    assert_eq!(kind, PlanEventKind::Done, "{}", last.text.to_display());
    let planned = planned.expect("a planned event");
    assert!(planned.contains("repaired in flight 1×"), "{planned}");

    // Every move from the third on is reported blocked, the repairs' too: no repair is
    // found, and the arm stops on the checked path it has (the first transit, which the
    // stop may catch before its first tick), before the hand ever reaches the part; the
    // part stays where the plan's first segment set it.
    let mut planner = running.0.pop().unwrap();
    cell_tests::signal(&mut planner, "-TERM");
    running.0.push(planner_blocking(&root, "3+"));
    std::thread::sleep(Duration::from_millis(800));
    let start = cell_tests::l_request(2, "l", 0.4, -0.15);
    let pending = plans.send(&start).unwrap();
    let mut touched = None;
    let last = events_to_the_end_with(&pending, |_| {
        if let Some(s) = latest(&state).filter(|s| s.part_attached != 0) {
            touched = Some(s.tick);
        }
    });
    let (kind, reason) = last.validate().unwrap();
    let text = last.text.to_display().to_string();
    assert_eq!(
        (kind, reason),
        (PlanEventKind::Aborted, FailureReason::GraphDisconnected),
        "{text}"
    );
    assert!(text.contains("no repair ahead of the arm"), "{text}");
    assert!(text.contains("CELL_TEST_BLOCK_MOVE"), "{text}");
    std::thread::sleep(Duration::from_millis(200));
    let before = latest(&state).expect("a state").part_pose;
    std::thread::sleep(Duration::from_secs(1));
    let rest = wait_state(&state, "the arm at rest", |s| {
        s.last_aborted_plan_id == 2 && s.velocities_rad_s.iter().all(|v| v.abs() < 1e-6)
    });
    assert_ne!(rest.mode, ExecutorMode::Fault.code(), "{rest:?}");
    assert_eq!(rest.queued_segments, 0);
    assert_eq!(
        (touched, rest.part_attached),
        (None, 0),
        "the hand held the part"
    );
    let moved_m = (0..3)
        .map(|i| rest.part_pose.translation_m[i] - before.translation_m[i])
        .map(|d| d * d)
        .sum::<f64>()
        .sqrt();
    assert!(
        moved_m < 1e-3,
        "the part moved {moved_m} m: {before:?} → {:?}",
        rest.part_pose
    );
    drop(running);
}

#[test]
fn cell_run_repairs_a_blocked_move_in_flight_or_ends_the_task_with_why() {
    // The supervised path a user runs: `cell run` and its children, the planner with the
    // test hook in its environment.
    let tasks = scratch_dir("in-flight-run").join("tasks.toml");
    std::fs::write(
        &tasks,
        "[[task]]\nname = \"L\"\nobject = \"l\"\nfrom = [0.4, -0.15, 0.3, 0]\nto = [0.55, 0.0, 1.2, 2]\n",
    )
    .unwrap();
    let run = |block: &str| {
        let (code, stdout, stderr) = run_to_end(
            cell_tests::cell_command("cell")
                .args([
                    "run",
                    "--no-log",
                    "--tasks",
                    tasks.to_str().unwrap(),
                    "--root",
                ])
                .arg(unique_root("in-flight-run"))
                .env(cell_planner::plan::BLOCK_MOVE_ENV, block),
        );
        (code, format!("{stdout}\n{stderr}"))
    };
    let (code, out) = run("3");
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("1 of 1 tasks succeeded"), "{out}");
    assert!(out.contains("re-planned in flight"), "{out}");
    let (code, out) = run("3+");
    assert_eq!(code, 1, "{out}");
    let lines: Vec<String> = out.lines().map(str::to_string).collect();
    let row = cell_tests::summary_row(&lines, "L");
    assert!(row.ends_with("aborted: GraphDisconnected"), "{row}\n{out}");
    assert!(out.contains("no repair ahead of the arm"), "{out}");
}
