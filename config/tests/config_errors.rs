//! Malformed cell files: each must fail with a message naming the line, key, value and fix.

use cell_config::{Cell, CellConfig, ConfigError, DEFAULT_CELL_TOML, parse_str};

fn error_of(text: &str) -> ConfigError {
    match parse_str(text, "bad.toml") {
        Ok(config) => panic!("accepted a malformed file:\n{text}\nas {config:?}"),
        Err(e) => e,
    }
}

/// Asserts the rendered message contains every fragment.
fn assert_message(text: &str, fragments: &[&str]) {
    let message = error_of(text).to_string();
    for fragment in fragments {
        assert!(
            message.contains(fragment),
            "message for\n{text}\nlacks `{fragment}`:\n{message}"
        );
    }
}

#[test]
fn shipped_file_equals_the_built_in_defaults() {
    let parsed = parse_str(DEFAULT_CELL_TOML, "cell.toml").unwrap();
    assert_eq!(parsed, CellConfig::default());
    // Where cargo runs the test from, not where it was built (a build cache shared by
    // checkouts in other folders keeps the binary).
    let dir = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".to_string());
    let on_disk = Cell::from_file(&std::path::Path::new(&dir).join("cell.toml"));
    assert_eq!(on_disk.unwrap().config, CellConfig::default());
}

#[test]
fn a_partial_file_keeps_the_other_defaults() {
    let config = parse_str("[pin]\nlength_m = 0.05\n", "partial.toml").unwrap();
    assert_eq!(config.pin.length_m, 0.05);
    assert_eq!(config.gripper, CellConfig::default().gripper);
}

#[test]
fn whole_numbers_are_accepted_for_float_keys() {
    let config = parse_str("[executor]\nrate_hz = 1000\n", "int.toml").unwrap();
    assert_eq!(config.executor.rate_hz, 1000.0);
}

#[test]
fn unknown_key_names_its_line_and_key() {
    assert_message(
        "[gripper]\nstroke_m = 0.085\nstroke_mm = 85\n",
        &[
            "bad.toml:3:",
            "`gripper.stroke_mm`",
            "unknown field `stroke_mm`",
            "stroke_m",
        ],
    );
}

#[test]
fn unknown_section_is_rejected() {
    assert_message(
        "\n[grippr]\nstroke_m = 0.085\n",
        &["bad.toml:2:", "unknown field `grippr`", "gripper"],
    );
}

#[test]
fn wrong_type_names_the_value_and_expected_type() {
    assert_message(
        "[pin]\nlength_m = \"thirty\"\n",
        &[
            "bad.toml:2:",
            "`pin.length_m`",
            "invalid type: string \"thirty\"",
            "expected f64",
        ],
    );
}

#[test]
fn wrong_array_length_is_rejected() {
    assert_message(
        "[robot]\nacceleration_limits_rad_s2 = [1.0, 2.0, 3.0]\n",
        &[
            "bad.toml:2:",
            "`robot.acceleration_limits_rad_s2`",
            "length 3",
            "6",
        ],
    );
}

#[test]
fn toml_syntax_error_names_the_line() {
    let e = error_of("[table\nsurface_z_m = 0.0\n");
    assert!(matches!(e, ConfigError::Parse { line: 1, .. }), "{e}");
}

#[test]
fn negative_pin_length_gives_the_allowed_range() {
    assert_message(
        "[pin]\nradius_m = 0.003\nlength_m = -0.03\n",
        &[
            "bad.toml:3",
            "`pin.length_m` = -0.03",
            "must be a number in (0, 0.5] m",
        ],
    );
}

#[test]
fn reversed_workspace_range_is_rejected() {
    assert_message(
        "[workspace]\nx_range_m = [0.8, 0.2]\n",
        &[
            "bad.toml:2",
            "`workspace.x_range_m` = [0.8, 0.2]",
            "min < max",
        ],
    );
}

#[test]
fn an_unknown_lean_choice_lists_the_two() {
    assert_message(
        "[planner]\nlean_choice = \"tallest\"\n",
        &[
            "bad.toml:2",
            "`planner.lean_choice` = \"tallest\"",
            "\"paper\" (the highest centre of mass) or \"margin\"",
        ],
    );
}

#[test]
fn unknown_logging_sink_lists_the_choices() {
    assert_message(
        "[logging]\nsink = \"printer\"\n",
        &[
            "bad.toml:2",
            "`logging.sink` = \"printer\"",
            "\"file\", \"spawn\", \"connect\", \"none\"",
        ],
    );
}

#[test]
fn arm_names_must_be_valid_and_unique() {
    let text = "[[arm]]\nname = \"left arm\"\n\n[[arm]]\nname = \"b\"\n\n[[arm]]\nname = \"b\"\n";
    let e = error_of(text);
    let problems = e.problems();
    assert_eq!(problems.len(), 2, "{e}");
    assert_eq!(problems[0].key, "arm[0].name");
    assert_eq!(problems[0].line, Some(2));
    assert!(problems[0].allowed.contains("letters, digits"));
    assert_eq!(problems[1].key, "arm[2].name");
    assert_eq!(problems[1].line, Some(8));
    assert!(problems[1].allowed.contains("unique"));
}

#[test]
fn an_arm_needs_a_name() {
    assert_message(
        "[[arm]]\nbase_position_m = [0.0, 0.0, 0.0]\n",
        &["bad.toml:1", "missing field `name`"],
    );
}

#[test]
fn no_arms_is_rejected() {
    assert_message("arm = []\n", &["`arm` = []", "at least one [[arm]]"]);
}

#[test]
fn pin_off_the_table_is_rejected() {
    assert_message(
        "[pin]\nposition_m = [2.0, 0.0]\n",
        &[
            "bad.toml:2",
            "`pin.position_m` = [2, 0]",
            "must stand on the table",
        ],
    );
}

#[test]
fn collision_step_wider_than_the_pin_is_rejected() {
    assert_message(
        "[planner]\ncollision_step_m = 0.008\n",
        &[
            "bad.toml:2",
            "`planner.collision_step_m` = 0.008",
            "pin's diameter",
        ],
    );
}

#[test]
fn out_of_range_rate_and_density_are_both_reported() {
    let e = error_of("[executor]\nrate_hz = 5000.0\n[planner]\ngrasp_density = 0\n");
    let keys: Vec<_> = e
        .problems()
        .iter()
        .map(|p| (p.key.as_str(), p.line))
        .collect();
    assert_eq!(
        keys,
        [
            ("planner.grasp_density", Some(4)),
            ("executor.rate_hz", Some(2))
        ],
        "{e}"
    );
    assert!(e.to_string().contains("from 1 to 64"), "{e}");
    assert!(e.to_string().contains("[10, 2000] Hz"), "{e}");
}

#[test]
fn negative_count_is_a_type_error() {
    assert_message(
        "[planner]\nyaw_samples = -3\n",
        &["bad.toml:2", "`planner.yaw_samples`", "-3"],
    );
}

#[test]
fn values_left_at_their_default_are_marked_as_such() {
    // The default collision step (2 mm) is too wide for a 0.5 mm pin: the problem lies in a
    // key the file does not state.
    let e = error_of("[pin]\nradius_m = 0.0005\n");
    assert_eq!(e.problems()[0].key, "planner.collision_step_m");
    assert_eq!(e.problems()[0].line, None);
    assert!(e.to_string().contains("bad.toml (default)"), "{e}");
}

#[test]
fn missing_file_names_the_path() {
    let e = Cell::from_file(std::path::Path::new("/nonexistent/cell.toml")).unwrap_err();
    let message = e.to_string();
    assert!(message.contains("/nonexistent/cell.toml"), "{message}");
    assert!(
        message.contains("embedded default cell is used"),
        "{message}"
    );
}

#[test]
fn a_split_cell_parses_and_keeps_the_other_endpoints() {
    let config = parse_str(
        "[bridge]\nremote_arms = [\"arm1\"]\nplanner_host.listen = [\"tls/10.0.0.1:7447\"]\narm_host.connect = [\"tls/10.0.0.1:7447\"]\n",
        "split.toml",
    )
    .unwrap();
    assert_eq!(config.bridge.remote_arms, ["arm1"]);
    assert!(config.bridge.planner_host.connect.is_empty());
    assert_eq!(config.bridge.link_timeout_s, 0.5);
    // Mutual TLS unless "none" is written out.
    assert!(config.bridge.security.is_mtls());
    assert_eq!(config.bridge.security.certs, "certs");
    let plain = parse_str(
        "[bridge]\nremote_arms = [\"arm1\"]\nplanner_host.listen = [\"tcp/10.0.0.1:7447\"]\narm_host.connect = [\"tcp/10.0.0.1:7447\"]\n[bridge.security]\nmode = \"none\"\n",
        "plain.toml",
    )
    .unwrap();
    assert!(!plain.bridge.security.is_mtls());
}

#[test]
fn bridge_mistakes_name_the_key_and_the_fix() {
    assert_message(
        "[bridge]\nremote_arms = [\"arm7\"]\n",
        &[
            "bridge.remote_arms[0]",
            "\"arm7\"",
            "must name an [[arm]] of the cell: arm1",
        ],
    );
    assert_message(
        "[bridge]\nplanner_host.listen = [\"10.0.0.1:7447\"]\n",
        &["bridge.planner_host.listen[0]", "tls/HOST:PORT"],
    );
    assert_message(
        "[bridge]\narm_host.connect = [\"tls/10.0.0.1:0\"]\n",
        &["bridge.arm_host.connect[0]", "tls/HOST:PORT"],
    );
    // Plain TCP only when the cell file says so, and TLS then is a mistake.
    assert_message(
        "[bridge]\narm_host.connect = [\"tcp/10.0.0.1:7447\"]\n",
        &[
            "bridge.arm_host.connect[0]",
            "tls/HOST:PORT",
            "mode = \"none\"",
        ],
    );
    assert_message(
        "[bridge]\narm_host.connect = [\"tls/10.0.0.1:7447\"]\nplanner_host.listen = [\"tcp/10.0.0.1:7447\"]\n[bridge.security]\nmode = \"none\"\n",
        &["bridge.arm_host.connect[0]", "tcp/HOST:PORT"],
    );
    assert_message(
        "[bridge.security]\nmode = \"tls\"\n",
        &["bridge.security.mode", "\"tls\"", "\"mtls\"", "\"none\""],
    );
    // Every interface is not an address the other host connects to.
    for wildcard in ["tls/0.0.0.0:7447", "tls/[::]:7447"] {
        assert_message(
            &format!("[bridge]\nplanner_host.listen = [\"{wildcard}\"]\n"),
            &["bridge.planner_host.listen[0]", "not every interface"],
        );
    }
    assert_message(
        "[bridge]\nremote_arms = [\"arm1\"]\narm_host.connect = []\n",
        &[
            "bridge.arm_host.connect",
            "must name the planner host's endpoint",
        ],
    );
    assert_message(
        "[bridge]\nlink_timeout_s = 0.0\n",
        &["bridge.link_timeout_s", "[0.05, 60]"],
    );
}

#[test]
fn physics_and_task_mistakes_name_their_keys_and_ranges() {
    let e = error_of(
        "[physics]\ntable_friction = -0.1\nsubsteps = 0\n[pin]\ntip = \"pointy\"\n[tasks]\ngoal_tolerance_mm = 0.0\n",
    );
    let keys: Vec<_> = e
        .problems()
        .iter()
        .map(|p| (p.key.as_str(), p.line))
        .collect();
    for expected in [
        ("physics.table_friction", Some(2)),
        ("physics.substeps", Some(3)),
        ("pin.tip", Some(5)),
        ("tasks.goal_tolerance_mm", Some(7)),
    ] {
        assert!(keys.contains(&expected), "{expected:?} missing: {e}");
    }
    let text = e.to_string();
    assert!(text.contains("\"flat\" or \"round\""), "{text}");
    assert!(text.contains("from 1 to 64"), "{text}");
    assert!(text.contains("(0, 1000] mm"), "{text}");
}

#[test]
fn robotiq_settings_name_their_key_and_fix() {
    assert_message(
        "[gripper]\ndriver = \"schunk\"\n",
        &["`gripper.driver` = \"schunk\"", "\"robotiq\""],
    );
    assert_message(
        "[gripper.robotiq]\ntransport = \"usb\"\n",
        &["bad.toml:2", "`gripper.robotiq.transport`", "\"rtu\""],
    );
    assert_message(
        "[gripper.robotiq]\naddress = \"gripper.local\"\n",
        &["`gripper.robotiq.address`", "host:port"],
    );
    assert_message(
        "[gripper.robotiq]\nbaud = 12345\n",
        &["`gripper.robotiq.baud` = 12345", "115200"],
    );
    assert_message(
        "[gripper.robotiq]\nunit_id = 0\n",
        &["`gripper.robotiq.unit_id` = 0", "1 to 247"],
    );
    // A simulated gripper links its pty at `device`: never a path under /dev.
    assert_message(
        "[gripper]\ndriver = \"robotiq\"\n[gripper.robotiq]\ntransport = \"rtu\"\n",
        &[
            "`gripper.robotiq.device` = \"/dev/ttyUSB0\"",
            "outside /dev",
        ],
    );
    // One serial line, one arm.
    assert_message(
        "[gripper]\ndriver = \"robotiq\"\n[gripper.robotiq]\ntransport = \"rtu\"\ndevice = \"/tmp/g\"\n[[arm]]\nname = \"a\"\n[[arm]]\nname = \"b\"\n",
        &["`gripper.robotiq.transport` = \"rtu\"", "one arm"],
    );
    let ok = "[gripper]\ndriver = \"robotiq\"\n[gripper.robotiq]\ntransport = \"rtu\"\ndevice = \"/tmp/g\"\n";
    assert!(parse_str(ok, "ok.toml").is_ok());
}

#[test]
fn tolerances_take_one_value_or_six_and_name_the_bad_joint() {
    let six = "[executor]\npath_tolerance_rad = [0.05, 0.05, 0.04, 0.08, 0.08, 0.1]\ngoal_tolerance_rad = 0.004\n";
    let config = parse_str(six, "six.toml").unwrap();
    assert_eq!(config.executor.path_tolerance_rad.get(3), 0.08);
    assert_eq!(config.executor.goal_tolerance_rad.get(5), 0.004);
    assert_message(
        "[executor]\npath_tolerance_rad = [0.05, 0.05]\n",
        &[
            "bad.toml:2:",
            "`executor.path_tolerance_rad`",
            "an array of 2 numbers",
            "six",
        ],
    );
    assert_message(
        "[executor]\ngoal_tolerance_rad = [0.001, 0.001, -0.001, 0.001, 0.001, 0.001]\n",
        &["executor.goal_tolerance_rad[2] (J3)", "-0.001", "(0, 0.5]"],
    );
    assert_message(
        "[executor]\npath_tolerance_rad = 0.01\ngoal_tolerance_rad = 0.02\n",
        &[
            "executor.goal_tolerance_rad",
            "must not exceed its path tolerance",
        ],
    );
}

#[test]
fn the_ros_section_defaults_to_off_on_loopback_and_names_its_bad_values() {
    let config = CellConfig::default();
    assert!(!config.ros.enabled);
    assert_eq!(
        (config.ros.domain_id, config.ros.interface.as_str()),
        (0, "127.0.0.1")
    );
    assert_message(
        "[ros]\ndomain_id = 233\n",
        &["ros.domain_id", "233", "0 … 232"],
    );
    assert_message(
        "[ros]\ninterface = \"eth0\"\n",
        &["ros.interface", "\"eth0\"", "IPv4 address"],
    );
    // At most the executor's rate: a state is published once.
    assert_message(
        "[executor]\nrate_hz = 250.0\n[ros]\njoint_state_rate_hz = 500.0\n",
        &["ros.joint_state_rate_hz", "500", "[1, 250]"],
    );
    let fast = parse_str(
        "[executor]\nrate_hz = 500.0\n[ros]\nenabled = true\njoint_state_rate_hz = 500.0\n",
        "ros.toml",
    )
    .unwrap();
    assert!(fast.ros.enabled);
}
