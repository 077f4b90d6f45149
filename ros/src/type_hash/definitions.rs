//! The fields of the ROS 2 types the face uses, as `.msg` text: the standard ones here (their
//! field lists are ROS 2's), control_msgs' from the interface files in `ros/interfaces/`
//! that the tests build into a package for rclpy. A service's and an action's own types
//! (`_Request`, `_Event`, `_SendGoal`, …) are made from those by ROS 2's rules.

/// The types the face sends or receives, as `--type-hashes` lists them.
pub const FACE_TYPES: &[&str] = &[
    "sensor_msgs/msg/JointState",
    "std_msgs/msg/Float64",
    "trajectory_msgs/msg/JointTrajectory",
    "control_msgs/action/FollowJointTrajectory_SendGoal",
    "control_msgs/action/FollowJointTrajectory_GetResult",
    "control_msgs/action/FollowJointTrajectory_FeedbackMessage",
    "action_msgs/srv/CancelGoal",
    "action_msgs/msg/GoalStatusArray",
    "cell_msgs/action/MovePart_SendGoal",
    "cell_msgs/action/MovePart_GetResult",
    "cell_msgs/action/MovePart_FeedbackMessage",
    "cell_msgs/msg/WorldState",
    "cell_msgs/srv/Command",
];

const MESSAGES: &[(&str, &str)] = &[
    ("builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec"),
    (
        "builtin_interfaces/msg/Duration",
        "int32 sec\nuint32 nanosec",
    ),
    (
        "std_msgs/msg/Header",
        "builtin_interfaces/Time stamp\nstring frame_id",
    ),
    ("std_msgs/msg/Float64", "float64 data"),
    (
        "sensor_msgs/msg/JointState",
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort",
    ),
    (
        "trajectory_msgs/msg/JointTrajectory",
        "std_msgs/Header header\nstring[] joint_names\ntrajectory_msgs/JointTrajectoryPoint[] points",
    ),
    (
        "trajectory_msgs/msg/JointTrajectoryPoint",
        "float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\nbuiltin_interfaces/Duration time_from_start",
    ),
    (
        "trajectory_msgs/msg/MultiDOFJointTrajectory",
        "std_msgs/Header header\nstring[] joint_names\ntrajectory_msgs/MultiDOFJointTrajectoryPoint[] points",
    ),
    (
        "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint",
        "geometry_msgs/Transform[] transforms\ngeometry_msgs/Twist[] velocities\ngeometry_msgs/Twist[] accelerations\nbuiltin_interfaces/Duration time_from_start",
    ),
    (
        "geometry_msgs/msg/Transform",
        "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation",
    ),
    (
        "geometry_msgs/msg/Twist",
        "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular",
    ),
    (
        "geometry_msgs/msg/Vector3",
        "float64 x\nfloat64 y\nfloat64 z",
    ),
    (
        "geometry_msgs/msg/Quaternion",
        "float64 x\nfloat64 y\nfloat64 z\nfloat64 w",
    ),
    (
        "geometry_msgs/msg/Pose",
        "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation",
    ),
    ("geometry_msgs/msg/Point", "float64 x\nfloat64 y\nfloat64 z"),
    ("unique_identifier_msgs/msg/UUID", "uint8[16] uuid"),
    (
        "service_msgs/msg/ServiceEventInfo",
        "uint8 event_type\nbuiltin_interfaces/Time stamp\nchar[16] client_gid\nint64 sequence_number",
    ),
    (
        "action_msgs/msg/GoalInfo",
        "unique_identifier_msgs/UUID goal_id\nbuiltin_interfaces/Time stamp",
    ),
    (
        "action_msgs/msg/GoalStatus",
        "action_msgs/GoalInfo goal_info\nint8 status",
    ),
    (
        "action_msgs/msg/GoalStatusArray",
        "action_msgs/GoalStatus[] status_list",
    ),
    (
        "control_msgs/msg/JointTolerance",
        include_str!("../../interfaces/control_msgs/msg/JointTolerance.msg"),
    ),
    (
        "control_msgs/msg/JointComponentTolerance",
        include_str!("../../interfaces/control_msgs/msg/JointComponentTolerance.msg"),
    ),
    (
        "cell_msgs/msg/TablePose",
        include_str!("../../interfaces/cell_msgs/msg/TablePose.msg"),
    ),
    (
        "cell_msgs/msg/ArmWorld",
        include_str!("../../interfaces/cell_msgs/msg/ArmWorld.msg"),
    ),
    (
        "cell_msgs/msg/WorldState",
        include_str!("../../interfaces/cell_msgs/msg/WorldState.msg"),
    ),
];

/// Services: request and response.
const SERVICES: &[(&str, &str)] = &[
    (
        "action_msgs/srv/CancelGoal",
        "action_msgs/GoalInfo goal_info\n---\nint8 return_code\naction_msgs/GoalInfo[] goals_canceling",
    ),
    (
        "cell_msgs/srv/Command",
        include_str!("../../interfaces/cell_msgs/srv/Command.srv"),
    ),
];

/// Actions: goal, result, feedback.
const ACTIONS: &[(&str, &str)] = &[
    (
        "control_msgs/action/FollowJointTrajectory",
        include_str!("../../interfaces/control_msgs/action/FollowJointTrajectory.action"),
    ),
    (
        "cell_msgs/action/MovePart",
        include_str!("../../interfaces/cell_msgs/action/MovePart.action"),
    ),
];

/// Part `index` of a definition split at its `---` lines.
fn part(text: &str, index: usize) -> Option<String> {
    let mut parts = vec![String::new()];
    for line in text.lines() {
        if line.trim() == "---" {
            parts.push(String::new());
        } else {
            let last = parts.last_mut().expect("one part at least");
            last.push_str(line);
            last.push('\n');
        }
    }
    parts.into_iter().nth(index)
}

fn lookup(table: &[(&str, &'static str)], name: &str) -> Option<&'static str> {
    table
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

/// The service `name`'s own types: `name` itself, `_Request`, `_Response` and `_Event`.
fn service_part(service: &str, suffix: &str, request: String, response: String) -> Option<String> {
    Some(match suffix {
        "" => format!(
            "{service}_Request request_message\n{service}_Response response_message\n{service}_Event event_message"
        ),
        "_Request" => request,
        "_Response" => response,
        "_Event" => format!(
            "service_msgs/ServiceEventInfo info\n{service}_Request[<=1] request\n{service}_Response[<=1] response"
        ),
        _ => return None,
    })
}

/// The fields of `name` as `.msg` text.
pub fn of(name: &str) -> Option<String> {
    if let Some(text) = lookup(MESSAGES, name) {
        return Some(text.to_string());
    }
    for (service, text) in SERVICES {
        if let Some(suffix) = name.strip_prefix(service) {
            return service_part(service, suffix, part(text, 0)?, part(text, 1)?);
        }
    }
    for (action, text) in ACTIONS {
        let Some(suffix) = name.strip_prefix(action) else {
            continue;
        };
        let uuid = "unique_identifier_msgs/UUID goal_id";
        return match suffix {
            "" => Some(format!(
                "{action}_Goal goal\n{action}_Result result\n{action}_Feedback feedback\n{action}_SendGoal send_goal_service\n{action}_GetResult get_result_service\n{action}_FeedbackMessage feedback_message"
            )),
            "_Goal" => part(text, 0),
            "_Result" => part(text, 1),
            "_Feedback" => part(text, 2),
            "_FeedbackMessage" => Some(format!("{uuid}\n{action}_Feedback feedback")),
            _ => {
                let (service, rest) = ["_SendGoal", "_GetResult"]
                    .iter()
                    .find_map(|s| suffix.strip_prefix(s).map(|rest| (*s, rest)))?;
                let full = format!("{action}{service}");
                let (request, response) = if service == "_SendGoal" {
                    (
                        format!("{uuid}\n{action}_Goal goal"),
                        "bool accepted\nbuiltin_interfaces/Time stamp".to_string(),
                    )
                } else {
                    (
                        uuid.to_string(),
                        format!("int8 status\n{action}_Result result"),
                    )
                };
                service_part(&full, rest, request, response)
            }
        };
    }
    None
}
