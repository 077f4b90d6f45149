//! The URDF a cell file names, read relative to the file.

use cell_config::Cell;
use cell_robot::RobotModel;

#[test]
fn missing_urdf_file_is_reported_when_the_model_loads() {
    let dir = std::env::temp_dir().join(format!("cell-robot-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("cell.toml");
    std::fs::write(&file, "[robot]\nurdf = \"missing.urdf\"\n").unwrap();
    let cell = Cell::from_file(&file).unwrap();
    let message = RobotModel::for_cell(&cell).unwrap_err().to_string();
    assert!(message.contains("missing.urdf"), "{message}");
    assert!(message.contains("builtin"), "{message}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_urdf_beside_the_cell_file_is_read_from_there() {
    let dir = std::env::temp_dir().join(format!("cell-robot-beside-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("cell.toml");
    std::fs::write(dir.join("arm.urdf"), cell_robot::IRB140_URDF).unwrap();
    std::fs::write(&file, "[robot]\nurdf = \"arm.urdf\"\n").unwrap();
    let cell = Cell::from_file(&file).unwrap();
    let model = RobotModel::for_cell(&cell).unwrap();
    assert_eq!(model, RobotModel::builtin().unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}
