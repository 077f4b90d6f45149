//! Two minutes of chaos on the supervised cell (`cell soak`): the planner and the executor
//! are killed and frozen at random while random tasks run. No task may hang, every kill
//! must be followed by a completed task, every done task must leave the part at its goal,
//! memory must stay within its bound and nothing may be left in shared memory. Alone in its test binary: the leftover check compares
//! /dev/shm before and after, so no other test's processes may touch it meanwhile.

use cell_tests::unique_root;

#[test]
fn two_minutes_of_kills_and_freezes_leave_no_task_hung_and_nothing_behind() {
    let (code, stdout, stderr) = cell_tests::run_to_end(cell_tests::cell_command("cell").args([
        "soak",
        "--minutes",
        "2",
        "--seed",
        "7",
        // Often enough that both children are hit in two minutes.
        "--chaos-interval-s",
        "4",
        "12",
        "--root",
        &unique_root("soak"),
    ]));
    let report = stdout
        .find("soak: ")
        .map(|at| &stdout[at..])
        .unwrap_or_else(|| panic!("no report\n{stdout}\n{stderr}"));
    assert!(report.contains("\n  hung: 0\n"), "{report}\n{stderr}");
    // The soak fails on anything it checks, a done task off its goal included.
    let verdict = report.lines().last().unwrap_or_default();
    assert!(code == 0 && verdict == "soak passed", "{report}\n{stderr}");
    assert!(
        report.contains("iceoryx2 files left (beyond global_mgmt): 0"),
        "{report}"
    );
    // The chaos really happened: kills that the launcher answered with restarts.
    let events: usize = report
        .lines()
        .find_map(|l| l.strip_prefix("chaos: "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    assert!(events >= 5, "{report}");
    let restarts: u32 = report
        .lines()
        .find_map(|l| l.strip_prefix("restarts: "))
        .map(|l| {
            l.split(", ")
                .filter_map(|r| r.rsplit(' ').next()?.parse::<u32>().ok())
                .sum()
        })
        .unwrap_or(0);
    assert!(restarts >= 1, "{report}");
    assert!(report.contains("kill → next done task: worst"), "{report}");
}
