//! Planner and executor as separate processes: a placement request is planned, streamed
//! and executed, and the part ends at its goal.

use std::time::{Duration, Instant};

use cell_config::CellConfig;
use cell_ipc::services::{self, create_node};
use cell_ipc::{
    FixedText, PlacementRequest, PlanEvent, PlanEventKind, ServiceNames, SupportMode, TablePose,
};
use cell_planner::graph::{PartPlan, PartSettings};
use cell_robot::GripperModel;
use cell_tests::unique_root;

fn request(id: u64) -> PlacementRequest {
    PlacementRequest {
        request_id: id,
        arm: FixedText::new("arm1").unwrap(),
        object: FixedText::new("1t1p").unwrap(),
        object_scale: 1.0,
        start: TablePose {
            x_m: 0.45,
            y_m: -0.1,
            yaw_rad: 0.0,
            placement_id: 0,
            _reserved: 0,
        },
        goal: TablePose {
            x_m: 0.5,
            y_m: 0.05,
            yaw_rad: 0.5,
            placement_id: 5,
            _reserved: 0,
        },
        support: SupportMode::Mixed.code(),
        start_from: cell_ipc::StartFrom::Request.code(),
    }
}

#[test]
fn a_request_is_planned_streamed_and_executed_to_its_goal() {
    let root = unique_root("cell-loop");
    let _processes = cell_tests::Terminated(vec![
        cell_tests::spawn_executor(&root),
        cell_tests::spawn_planner(&root),
    ]);
    let names = ServiceNames::new(&root);
    let node = create_node("cell-loop-test").unwrap();
    let client = services::plan_client(&node, &names).unwrap();
    let state = services::state_subscriber(&node, &names, "arm1").unwrap();
    // Wait for both processes: the executor publishes state, the planner serves.
    std::thread::sleep(Duration::from_millis(800));

    let pending = client.send(&request(42)).unwrap();
    let mut events: Vec<PlanEvent> = Vec::new();
    let start = Instant::now();
    while events
        .last()
        .is_none_or(|e| !PlanEventKind::try_from(e.kind).unwrap().is_terminal())
    {
        assert!(
            start.elapsed() < Duration::from_secs(90),
            "no terminal event: {events:?}"
        );
        while let Some(response) = pending.receive().unwrap() {
            events.push(*response.payload());
        }
        client.wait(Duration::from_millis(50));
    }
    let kinds: Vec<PlanEventKind> = events.iter().map(|e| e.validate().unwrap().0).collect();
    assert_eq!(kinds.first(), Some(&PlanEventKind::Accepted), "{events:?}");
    assert_eq!(kinds.get(1), Some(&PlanEventKind::Planned), "{events:?}");
    assert_eq!(kinds.last(), Some(&PlanEventKind::Done), "{events:?}");
    assert_eq!(kinds.iter().filter(|k| k.is_terminal()).count(), 1);
    assert!(events.iter().all(|e| e.request_id == 42));

    // The part rests at the goal within 1 mm and 1°.
    let config = CellConfig::default();
    let part = PartPlan::compute(
        "1t1p",
        &PartSettings::from_config(&config),
        &GripperModel::new(config.gripper.clone()),
    )
    .unwrap();
    let goal = PartPlan::world_pose(&part.planar[5], 0.5, 0.05, 0.5, 0.0);
    std::thread::sleep(Duration::from_millis(50));
    let s = cell_tests::newest_state(&state);
    let error = goal.inverse() * s.part_pose.to_isometry();
    assert!(
        error.translation.vector.norm() < 1e-3,
        "position error {} m",
        error.translation.vector.norm()
    );
    assert!(
        error.rotation.angle() < 1f64.to_radians(),
        "angle error {} rad",
        error.rotation.angle()
    );
    assert_eq!(s.part_attached, 0);
}
