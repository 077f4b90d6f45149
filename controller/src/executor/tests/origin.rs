//! Whose stop it is: an operator's stop given on the arm's own host is lifted only there;
//! the planner host's resume or reset (carried by the bridge) is refused, and changes
//! nothing, until then.

use cell_ipc::{CommandKind, CommandOrigin};

use super::*;

#[test]
fn a_stop_given_on_the_arms_host_is_lifted_only_there() {
    let remote = |kind| Order::of(kind, CommandOrigin::RemoteOperator, 0.0);
    let remote_cell = |kind| Order::of(kind, CommandOrigin::RemoteCell, 0.0);
    assert_eq!(remote(CommandKind::Stop), Order::RemoteStop);
    assert_eq!(remote_cell(CommandKind::Stop), Order::CellStop);
    assert_eq!(remote_cell(CommandKind::Reset), Order::RemoteReset);

    let (mut ex, mut sim) = setup();
    submit(&mut ex, move_j1(1, 0, 1, 0.0, 1.0, 2.0)).unwrap();
    run(&mut ex, &mut sim, 100);
    ex.apply(Order::Stop, &sim.state()).unwrap();
    run(&mut ex, &mut sim, 300);
    assert_eq!(ex.mode(), ExecutorMode::Holding);
    for order in [
        remote(CommandKind::Resume),
        remote(CommandKind::Reset),
        remote_cell(CommandKind::Reset),
    ] {
        assert_eq!(
            ex.apply(order, &sim.state()),
            Err(CommandRefusal::StoppedOnItsHost),
            "{order:?}"
        );
        assert!(ex.status().operator_hold, "{order:?} lifted the stop");
    }
    // A remote stop on top does not make it the planner host's to lift.
    ex.apply(remote(CommandKind::Stop), &sim.state()).unwrap();
    assert_eq!(
        ex.apply(remote(CommandKind::Reset), &sim.state()),
        Err(CommandRefusal::StoppedOnItsHost)
    );
    assert_eq!(ex.apply(Order::Reset, &sim.state()), Ok(ExecutorMode::Idle));
    assert!(!ex.status().operator_hold);

    // A stop from the planner's host is lifted from there, or here.
    for lift in [remote(CommandKind::Reset), Order::Reset] {
        let (mut ex, mut sim) = setup();
        submit(&mut ex, move_j1(2, 0, 1, 0.0, 1.0, 2.0)).unwrap();
        run(&mut ex, &mut sim, 100);
        ex.apply(remote(CommandKind::Stop), &sim.state()).unwrap();
        run(&mut ex, &mut sim, 300);
        assert!(ex.status().operator_hold);
        assert_eq!(
            ex.apply(lift, &sim.state()),
            Ok(ExecutorMode::Idle),
            "{lift:?}"
        );
    }
}
