//! `cell-ros` as a user starts it: the type hashes it lists, and a bad cell file refused
//! with what is wrong.

use std::process::Command;

fn cell_ros() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cell-ros"))
}

#[test]
fn type_hashes_lists_every_type_of_the_face_with_the_kilted_hash() {
    let out = cell_ros().arg("--type-hashes").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains(
            "sensor_msgs/msg/JointState RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
        ),
        "{text}"
    );
    // control_msgs', the standard ones and the cell's own (cell_msgs).
    assert_eq!(text.lines().count(), 13, "{text}");
    assert!(
        text.contains("cell_msgs/action/MovePart_SendGoal RIHS01_"),
        "{text}"
    );
    assert!(text.lines().all(|l| l.contains(" RIHS01_")), "{text}");
}

#[test]
fn a_bad_ros_section_is_refused_with_its_key_and_what_is_allowed() {
    let dir = std::env::temp_dir().join(format!("cell-ros-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("cell.toml");
    std::fs::write(&file, "[ros]\nenabled = true\ninterface = \"lo\"\n").unwrap();
    let out = cell_ros().arg("--config").arg(&file).output().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("ros.interface"), "{err}");
    assert!(err.contains("IPv4 address"), "{err}");
}
