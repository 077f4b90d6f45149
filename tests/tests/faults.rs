//! Killing processes mid-task (kill -9): the survivors notice, report, and the restarted
//! process serves new requests without manual cleanup.

use std::process::Child;
use std::time::{Duration, Instant};

use cell_ipc::services::{self, Pending, RequestClient, StateSubscriber, create_node};
use cell_ipc::{
    ExecutorMode, FailureReason, PlacementRequest, PlanEvent, PlanEventKind, ServiceNames,
};
use cell_tests::{signal, spawn_executor, spawn_planner, unique_root};

fn request(id: u64) -> PlacementRequest {
    cell_tests::l_request(id, "l", 0.4, -0.15)
}

/// Events of `pending` until `stop` says so or 60 s pass.
fn events_until(
    client: &RequestClient<PlacementRequest, PlanEvent>,
    pending: &Pending<PlacementRequest, PlanEvent>,
    events: &mut Vec<PlanEvent>,
    stop: impl Fn(&PlanEvent) -> bool,
) -> Option<Instant> {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) {
        while let Some(r) = pending.receive().unwrap() {
            let e = *r.payload();
            events.push(e);
            if stop(&e) {
                return Some(Instant::now());
            }
        }
        client.wait(Duration::from_millis(2));
    }
    None
}

/// After a restart: a new task runs to done; then both processes are stopped.
fn next_task_completes(
    client: &RequestClient<PlacementRequest, PlanEvent>,
    exec: Child,
    plan: Child,
) {
    // Stopped and reaped however this ends, a failed assertion too.
    let _children = cell_tests::Terminated(vec![exec, plan]);
    std::thread::sleep(Duration::from_millis(800));
    let pending = client.send(&request(2)).unwrap();
    let mut events = Vec::new();
    events_until(client, &pending, &mut events, |e| kind(e).is_terminal()).expect("terminal event");
    assert_eq!(
        kind(events.last().unwrap()),
        PlanEventKind::Done,
        "{events:?}"
    );
}

fn kind(e: &PlanEvent) -> PlanEventKind {
    e.validate().unwrap().0
}

/// A state published at least 20 ms from now (waiting for one if the publisher lags).
fn state_now(state: &StateSubscriber) -> cell_ipc::JointState {
    std::thread::sleep(Duration::from_millis(20));
    cell_tests::newest_state(state)
}

#[test]
fn a_killed_executor_aborts_its_task_and_a_restarted_one_serves_the_next() {
    let root = unique_root("kill-executor");
    let mut exec = spawn_executor(&root);
    let plan = spawn_planner(&root);
    std::thread::sleep(Duration::from_millis(800));
    let names = ServiceNames::new(&root);
    let node = create_node("kill-executor-test").unwrap();
    let client = services::plan_client(&node, &names).unwrap();

    let pending = client.send(&request(1)).unwrap();
    let mut events = Vec::new();
    events_until(&client, &pending, &mut events, |e| {
        kind(e) == PlanEventKind::Executing
    })
    .expect("executing");
    let killed = Instant::now();
    signal(&mut exec, "-KILL");
    let reported = events_until(&client, &pending, &mut events, |e| kind(e).is_terminal())
        .expect("terminal event");
    let last = events.last().unwrap();
    assert_eq!(
        last.validate().unwrap(),
        (PlanEventKind::Aborted, FailureReason::ExecutorGone)
    );
    let latency = reported - killed;
    eprintln!("executor death reported after {latency:?}");
    assert!(latency < Duration::from_millis(500), "{latency:?}");

    exec = spawn_executor(&root);
    next_task_completes(&client, exec, plan);
}

#[test]
fn a_killed_planner_leaves_the_arm_holding_and_a_restarted_one_serves_the_next() {
    let root = unique_root("kill-planner");
    let exec = spawn_executor(&root);
    let mut plan = spawn_planner(&root);
    std::thread::sleep(Duration::from_millis(800));
    let names = ServiceNames::new(&root);
    let node = create_node("kill-planner-test").unwrap();
    let client = services::plan_client(&node, &names).unwrap();
    let state = services::state_subscriber(&node, &names, "arm1").unwrap();

    let pending = client.send(&request(1)).unwrap();
    let mut events = Vec::new();
    events_until(&client, &pending, &mut events, |e| {
        kind(e) == PlanEventKind::Executing
    })
    .expect("executing");
    signal(&mut plan, "-KILL");
    // What was accepted runs to its end, then the underrun stop holds the arm.
    let start = Instant::now();
    let held = loop {
        let s = state_now(&state);
        if s.mode == ExecutorMode::Holding.code() {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "arm never held: mode {}",
            s.mode
        );
    };
    let later = state_now(&state);
    assert!(later.tick > held.tick, "the control loop stopped");
    assert_eq!(
        later.positions_rad, held.positions_rad,
        "moved while holding"
    );

    plan = spawn_planner(&root);
    next_task_completes(&client, exec, plan);
}
