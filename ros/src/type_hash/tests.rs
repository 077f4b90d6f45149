use super::*;

/// The hashes the real Kilted rosidl generator gives (`../shared/ros2/NOTES.md`, and the
/// type-description files of the PyPI wheels).
const KILTED: &[(&str, &str)] = &[
    (
        "sensor_msgs/msg/JointState",
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
    ),
    (
        "trajectory_msgs/msg/JointTrajectory",
        "RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e",
    ),
    (
        "control_msgs/action/FollowJointTrajectory_SendGoal",
        "RIHS01_b13789dddc325a7a962825c45e28c77d37237ec129dd0c34dc5994562938c57f",
    ),
    (
        "control_msgs/action/FollowJointTrajectory_GetResult",
        "RIHS01_e3ceb38e3e1867c8dc0f46014df26e90eb93422f27e9e97f936e07f94be4bc8b",
    ),
    (
        "control_msgs/action/FollowJointTrajectory_FeedbackMessage",
        "RIHS01_95618cc73912d99b9acaa17d2da5e832cb0bfdeede7534fa8ec600feca2a6c4b",
    ),
    (
        "action_msgs/srv/CancelGoal",
        "RIHS01_573d8b0a534451d7bc2ac8c5ffde8ac14b8593b7001175d0cd6516dcbeb8689a",
    ),
    (
        "action_msgs/msg/GoalStatusArray",
        "RIHS01_6c1684b00f177d37438febe6e709fc4e2b0d4248dca4854946f9ed8b30cda83e",
    ),
    (
        "std_msgs/msg/Float64",
        "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a",
    ),
];

#[test]
fn every_type_of_the_face_hashes_as_the_kilted_generator_does() {
    for (name, expected) in KILTED {
        assert_eq!(type_hash(name).unwrap(), *expected, "{name}");
    }
    // The list `--type-hashes` prints is these, and the cell's own (checked against the
    // package the tests generate from `ros/interfaces/cell_msgs`: tests/tests/ros.rs).
    let listed: Vec<&str> = face_types()
        .iter()
        .map(|(n, _)| *n)
        .filter(|n| !n.starts_with("cell_msgs/"))
        .collect();
    let mut known: Vec<&str> = KILTED.iter().map(|(n, _)| *n).collect();
    known.sort();
    let mut sorted = listed.clone();
    sorted.sort();
    assert_eq!(sorted, known);
}

#[test]
fn the_hash_changes_with_a_name_a_type_or_the_order() {
    let json = hashed_json("std_msgs/msg/Float64").unwrap();
    assert_eq!(
        json,
        "{\"type_description\": {\"type_name\": \"std_msgs/msg/Float64\", \"fields\": [{\"name\": \"data\", \"type\": {\"type_id\": 11, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}]}, \"referenced_type_descriptions\": []}"
    );
    let f = |line: &str| field(line, "pkg").unwrap().unwrap();
    assert_eq!(
        (f("float64[] a").type_id, f("float64[] a").capacity),
        (155, 0)
    );
    assert_eq!(
        (f("uint8[16] a").type_id, f("uint8[16] a").capacity),
        (51, 16)
    );
    assert_eq!(
        (f("pkg/T[<=1] a").type_id, f("pkg/T[<=1] a").nested.as_str()),
        (97, "pkg/msg/T")
    );
    assert_eq!(
        (f("string<=8 a").type_id, f("string<=8 a").string_capacity),
        (21, 8)
    );
    assert_eq!(f("T a").nested, "pkg/msg/T", "a type of the same package");
    assert_eq!(field("int32 OK = 0", "pkg").unwrap(), None);
    assert_eq!(field("uint16 X_AXIS=1", "pkg").unwrap(), None);
    assert!(field("strin a", "pkg").is_err());
    assert!(field("float64[x] a", "pkg").is_err());
    assert!(matches!(
        fields("nope/msg/Nope"),
        Err(DefinitionError::Unknown(_))
    ));
}
