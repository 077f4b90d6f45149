use cell_config::CellConfig;
use cell_robot::RobotModel;
use nalgebra::Isometry3;

use super::*;
use crate::executor::setup;

/// A segment that starts where the simulated arm rests and moves J1 a little.
fn small_move(plan: u64) -> Box<TrajectorySegment> {
    let mut s = Box::new(TrajectorySegment {
        plan_id: plan,
        waypoint_count: 2,
        ..TrajectorySegment::default()
    });
    s.waypoints[0].positions_rad = setup::HOME;
    s.waypoints[1].positions_rad = setup::HOME;
    s.waypoints[1].positions_rad[0] += 0.01;
    s.waypoints[1].time_from_start_s = 1.0;
    s
}

#[test]
fn a_stop_reaches_the_control_logic_on_the_next_tick_whatever_is_queued() {
    let config = CellConfig::default();
    let robot = RobotModel::builtin().unwrap();
    let (mut executor, mut driver) =
        setup::simulated_arm(&config, robot, Isometry3::identity()).expect("simulated arm");
    let channels = Channels::new(setup::channel_sizes());
    let mut lost = 0;
    // A segment runs; the segment queue is then filled to the brim.
    executor.submit(small_move(1)).unwrap();
    executor.tick(0.004, &driver.state());
    let mut id = 0;
    while let Some(mut slot) = channels.free.pop() {
        *slot = *small_move(2);
        id += 1;
        if channels.segments.push((id, slot)).is_err() {
            break;
        }
    }
    assert!(channels.segments.is_full());
    id += 1;
    channels.commands.push((id, Order::Stop)).unwrap();
    serve_inputs(&mut executor, &mut driver, &channels, &mut lost);
    assert_eq!(executor.mode(), ExecutorMode::Stopping);
    let answered_stop = std::iter::from_fn(|| channels.results.pop()).any(|r| {
        matches!(r, ControlResult::Command { id: i, result: Ok(ExecutorMode::Stopping) } if i == id)
    });
    assert!(answered_stop);
    assert_eq!(lost, 0);

    // The urgent flag, for a stop the IPC thread could not queue, works alike.
    let (mut executor, mut driver) = setup::simulated_arm(
        &config,
        RobotModel::builtin().unwrap(),
        Isometry3::identity(),
    )
    .expect("simulated arm");
    executor.submit(small_move(3)).unwrap();
    executor.tick(0.004, &driver.state());
    channels.urgent_stop.store(true, Ordering::Release);
    serve_inputs(&mut executor, &mut driver, &channels, &mut lost);
    assert_eq!(executor.mode(), ExecutorMode::Stopping);
    assert!(!channels.urgent_stop.load(Ordering::Acquire));
}

#[test]
fn every_segment_box_has_room_in_the_free_list() {
    let channels = Channels::new(setup::channel_sizes());
    let boxes: Vec<_> = std::iter::from_fn(|| channels.free.pop()).collect();
    assert!(boxes.len() > setup::channel_sizes().segments + setup::QUEUE_CAPACITY);
    for b in boxes {
        assert!(channels.free.push(b).is_ok());
    }
    assert!(channels.free.is_full());
}
