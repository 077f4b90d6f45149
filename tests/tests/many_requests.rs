//! 200 back-to-back requests against a running planner and executor: every request ends in
//! exactly one terminal event, none lost, none duplicated.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use cell_ipc::services::{self, Pending, create_node};
use cell_ipc::{PlacementRequest, PlanEvent, PlanEventKind, ServiceNames};
use cell_tests::unique_root;

/// Request `id`: most start out of reach (planned and failed at once), every tenth names
/// an unknown object, every 50th is a real task that runs.
fn request(id: u64) -> PlacementRequest {
    let (object, x) = match id {
        id if id % 50 == 0 => ("l", 0.4),
        id if id % 10 == 0 => ("teapot", 0.4),
        _ => ("l", 0.93),
    };
    let y = match id {
        id if id % 50 == 0 || id % 10 == 0 => -0.15,
        _ => 0.55,
    };
    cell_tests::l_request(id, object, x, y)
}

#[test]
fn two_hundred_requests_each_end_exactly_once() {
    let root = unique_root("many");
    let executor = cell_tests::spawn_executor(&root);
    let planner = cell_tests::spawn_planner(&root);
    let _stop = cell_tests::Terminated(vec![planner, executor]);
    std::thread::sleep(Duration::from_millis(800));
    let names = ServiceNames::new(&root);
    let node = create_node("many-requests-test").unwrap();
    let client = services::plan_client(&node, &names).unwrap();

    let total = 200u64;
    let window = services::MAX_OPEN_PLAN_REQUESTS - 4;
    let mut next = 1u64;
    let mut open: HashMap<u64, Pending<PlacementRequest, PlanEvent>> = HashMap::new();
    let mut terminal: HashMap<u64, Vec<PlanEventKind>> = HashMap::new();
    let start = Instant::now();
    while (terminal.len() as u64) < total {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "{} of {total} ended",
            terminal.len()
        );
        while next <= total && open.len() < window {
            open.insert(next, client.send(&request(next)).unwrap());
            next += 1;
        }
        let mut finished = Vec::new();
        for (id, pending) in &open {
            while let Some(r) = pending.receive().unwrap() {
                let e = *r.payload();
                assert_eq!(e.request_id, *id, "an event for another request");
                let kind = e.validate().unwrap().0;
                if kind.is_terminal() {
                    terminal.entry(*id).or_default().push(kind);
                    finished.push(*id);
                }
            }
        }
        for id in finished {
            open.remove(&id);
        }
        client.wait(Duration::from_millis(5));
    }
    // Late duplicates would arrive after the last one ended.
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(terminal.len() as u64, total);
    assert!(
        terminal.values().all(|kinds| kinds.len() == 1),
        "duplicates"
    );
    let done = terminal
        .values()
        .filter(|k| k[0] == PlanEventKind::Done)
        .count();
    assert_eq!(done, 4, "the four reachable requests complete");
    assert_eq!(
        terminal
            .values()
            .filter(|k| k[0] == PlanEventKind::Failed)
            .count(),
        196
    );
}
