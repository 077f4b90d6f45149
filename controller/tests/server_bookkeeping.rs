//! The executor's IPC server over real shared memory, with the control thread played by
//! the test: every request gets exactly one answer, whatever the bounds between the
//! threads, and a stop that has to wait raises the urgent flag.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use cell_config::CellConfig;
use cell_controller::executor::control_loop::{ChannelSizes, Channels, ControlResult};
use cell_controller::executor::server::ExecutorServer;
use cell_controller::executor::setup::{self, HOME};
use cell_ipc::services::{self, Pending, create_node};
use cell_ipc::{
    AckStatus, CommandAck, CommandKind, ExecutorCommand, ExecutorMode, RejectReason, SegmentAck,
    ServiceNames, TrajectorySegment,
};
use cell_robot::{GripperModel, RobotModel};
use nalgebra::Isometry3;

fn segment(plan: u64) -> TrajectorySegment {
    let mut s = TrajectorySegment {
        plan_id: plan,
        waypoint_count: 2,
        ..TrajectorySegment::default()
    };
    s.waypoints[0].positions_rad = HOME;
    s.waypoints[1].positions_rad = HOME;
    s.waypoints[1].time_from_start_s = 0.5;
    s
}

/// Steps the server until `pending` has its answer (checking there is only one).
fn answer<Req, Resp>(pending: &Pending<Req, Resp>, server: &mut ExecutorServer) -> Option<Resp>
where
    Req: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy,
    Resp: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy,
{
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(300) {
        server.step().unwrap();
        if let Some(r) = pending.receive().unwrap() {
            let value = *r.payload();
            assert!(
                pending.receive().unwrap().is_none(),
                "a second answer to one request"
            );
            return Some(value);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    None
}

#[test]
fn bounded_hand_over_answers_everything_once_and_flags_a_waiting_stop() {
    let root = format!("server-test-{}", std::process::id());
    let names = ServiceNames::new(&root);
    let config = CellConfig::default();
    let robot = RobotModel::builtin().unwrap();
    let gripper = GripperModel::new(config.gripper.clone());
    let limits = setup::motion_limits(&config, &robot, &gripper, &Isometry3::identity());
    // Tight bounds: one command and two segments in flight.
    let channels = Channels::new(ChannelSizes {
        segments: 2,
        commands: 1,
        executor_queue: 4,
    });
    let node = create_node("server-test").unwrap();
    let mut server = ExecutorServer::new(&node, &names, "arm1", channels.clone(), limits).unwrap();
    let client_node = create_node("server-test-client").unwrap();
    let trajectory = services::trajectory_client(&client_node, &names, "arm1").unwrap();
    let commands = services::command_client(&client_node, &names, "arm1").unwrap();

    // Three segments: two are handed over, the third waits in shared memory.
    let pending: Vec<_> = (1..=3)
        .map(|p| trajectory.send(&segment(p)).unwrap())
        .collect();
    // A segment the server refuses itself (beyond the joint limits), answered at once.
    let mut bad = segment(9);
    bad.waypoints[1].positions_rad[1] = 3.0;
    let refused = trajectory.send(&bad).unwrap();
    server.step().unwrap();
    assert_eq!(channels.segments.len(), 2);
    assert_eq!(server.in_flight(), 2);

    // Hold, then stop: the hold fills the one command slot, the stop waits and is flagged.
    let hold = commands
        .send(&ExecutorCommand::new(1, CommandKind::Hold))
        .unwrap();
    let stop = commands
        .send(&ExecutorCommand::new(2, CommandKind::Stop))
        .unwrap();
    server.step().unwrap();
    assert_eq!(channels.commands.len(), 1);
    assert!(channels.urgent_stop.load(Ordering::Acquire));

    // The test plays the control thread: it answers what it took.
    let mut handed = Vec::new();
    while let Some((id, slot)) = channels.segments.pop() {
        handed.push(slot.plan_id);
        channels.recycle(slot);
        channels
            .results
            .push(ControlResult::Segment { id, result: Ok(()) })
            .unwrap();
    }
    assert_eq!(handed, [1, 2]);
    let (id, kind) = channels.commands.pop().unwrap();
    assert_eq!(kind, cell_controller::executor::Order::Hold);
    channels
        .results
        .push(ControlResult::Command {
            id,
            result: Ok(ExecutorMode::Holding),
        })
        .unwrap();

    let ack: SegmentAck = answer(&refused, &mut server).expect("the refusal");
    assert_eq!(
        ack.validate(),
        Ok((AckStatus::Rejected, RejectReason::JointLimit))
    );
    assert!(
        ack.text.to_display().contains("J2"),
        "{}",
        ack.text.to_display()
    );
    for (p, pending) in pending.iter().take(2).enumerate() {
        let ack: SegmentAck = answer(pending, &mut server).expect("an ack");
        assert_eq!(ack.plan_id, p as u64 + 1);
        assert_eq!(ack.validate().unwrap().0, AckStatus::Accepted);
    }
    let ack: CommandAck = answer(&hold, &mut server).expect("the hold's ack");
    assert_eq!((ack.sequence, ack.accepted), (1, 1));
    // Now the stop and the third segment are handed over.
    server.step().unwrap();
    assert_eq!(
        channels.commands.pop().map(|c| c.1),
        Some(cell_controller::executor::Order::Stop)
    );
    let (_, third) = channels.segments.pop().expect("the third segment");
    assert_eq!(third.plan_id, 3);
    assert!(
        answer(&stop, &mut server).is_none(),
        "answered before the control thread"
    );
}
