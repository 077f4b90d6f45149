//! The control loop's threads and channels: an urgent stop reaches the logic on the next
//! tick, every segment box comes back to the free list, and the robot-paced clock keeps
//! the robot's time however its messages come.

use cell_config::CellConfig;
use cell_robot::RobotModel;
use nalgebra::Isometry3;

use super::*;
use crate::executor::setup;
use crate::executor::tick_clock::RobotClock;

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

/// The periods a robot-paced loop moves the path over `ticks` (None: a tick without the
/// robot's message; Some(c): a message reporting c cycles).
fn path_periods(ticks: &[Option<u32>]) -> u32 {
    let mut clock = RobotClock::default();
    ticks
        .iter()
        .map(|t| match t {
            None => clock.unheard(),
            Some(cycles) => clock.heard(*cycles),
        })
        .sum()
}

#[test]
fn the_robot_paced_path_keeps_the_robots_cycles_however_its_messages_come() {
    // On time: a period a message.
    assert_eq!(path_periods(&[Some(1); 10]), 10);
    // One lost: the tick without it moved the path, the next message's count of two pays
    // it back.
    assert_eq!(path_periods(&[Some(1), None, Some(2), Some(1)]), 4);
    // Three late and delivered together: two ticks ran without them.
    assert_eq!(path_periods(&[Some(1), None, None, Some(3), Some(1)]), 5);
    // A controller held by its host for three cycles that ran one of them: its clock went
    // on by two while two ticks ran without it. The path waits the tick it ran ahead
    // (a rule that forgot it after one message would be a period ahead for good: 5).
    assert_eq!(
        path_periods(&[Some(1), None, None, Some(1), Some(1), Some(1)]),
        4
    );
    // Long silence (a controller gone and restarted, counting from one): the ticks run
    // meanwhile are not paid back by a path frozen after it.
    let mut ticks = vec![None; 300];
    ticks.extend([Some(1), Some(1)]);
    assert_eq!(path_periods(&ticks), 302);
}
