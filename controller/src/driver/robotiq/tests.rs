//! The driver against a simulated 2F-85 on a Modbus TCP port.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use super::*;

fn settings(address: SocketAddr, activation_s: f64) -> RobotiqSettings {
    RobotiqSettings {
        endpoint: Endpoint::Tcp(address),
        unit_id: 9,
        timeout: Duration::from_millis(50),
        poll_period: Duration::from_millis(10),
        speed: 255,
        force: 100,
        activation_timeout: Duration::from_secs_f64(activation_s),
        stroke_m: 0.085,
    }
}

#[test]
fn no_gripper_there_is_a_clear_error_within_the_activation_timeout() {
    // A port nothing listens on: bind one, note it, let it go.
    let address = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let started = Instant::now();
    let Err(e) = RobotiqLink::start(settings(address, 0.3)) else {
        panic!("activated a gripper that is not there");
    };
    let text = format!("{e:#}");
    assert!(started.elapsed() < Duration::from_secs(2), "{text}");
    assert!(text.contains("did not activate"), "{text}");
    assert!(text.contains(&address.to_string()), "{text}");
    assert!(text.contains("unit id 9"), "{text}");
}

#[test]
fn the_cells_jaw_speed_and_address_become_rsp_and_the_arms_port() {
    let mut cell = CellConfig::default();
    cell.gripper.robotiq.address = "10.0.0.5:502".into();
    cell.gripper.jaw_speed_m_s = 0.150;
    let s = RobotiqSettings::of_cell(&cell, 2).unwrap();
    assert_eq!(s.speed, 255);
    assert!(matches!(s.endpoint, Endpoint::Tcp(a) if a.to_string() == "10.0.0.5:504"));
    cell.gripper.jaw_speed_m_s = 0.020;
    assert_eq!(RobotiqSettings::of_cell(&cell, 0).unwrap().speed, 0);
    cell.gripper.jaw_speed_m_s = 0.1;
    // 100 mm/s is 80 of the 130 mm/s above the slowest: 157 of 255.
    assert_eq!(RobotiqSettings::of_cell(&cell, 0).unwrap().speed, 157);
}
