"""A ROS 2 client of the cell's own interfaces (cell_msgs, built from ros/interfaces/):
the MovePart action, /cell/world_state and the /cell/command service (rclpy, Fast DDS).

Usage: cell.py CASE. CASE is one of
  move      the default cell's "L reorientation" task, to its end
  unknown   a move of an object the cell does not know
  cancel    the L reorientation, cancelled once it executes
  commands  speed 40 % of arm1, then an unknown command, then a command to an unknown arm
  while_planned  the move, and at once a 4 s FollowJointTrajectory goal that starts while
                 the cell plans the move (the move waits for it, then runs)
Prints one JSON line: the goal's status (4 succeeded, 5 canceled, 6 aborted) and result,
the feedback phases seen, the world state after it; or the commands' answers.
"""
import json
import math
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from cell_msgs.action import MovePart
from cell_msgs.msg import TablePose, WorldState
from cell_msgs.srv import Command


def spin_until(node, done, seconds):
    end = time.monotonic() + seconds
    while not done() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
    return done()


def world_of(msg):
    return [
        {
            "arm": a.arm,
            "mode": a.mode,
            "part_object": a.part_object,
            "part_status": a.part_status,
            "part_position": [a.part_pose.position.x, a.part_pose.position.y, a.part_pose.position.z],
            "gripper_opening": a.gripper_opening,
        }
        for a in msg.arms
    ]


def goal_of(case):
    g = MovePart.Goal()
    g.name = "ros " + case
    g.object = "teapot" if case == "unknown" else "l"
    g.has_from = True
    g.from_pose = TablePose(x=0.6, y=-0.3, yaw=0.3, placement=0)
    g.to_pose = TablePose(x=0.65, y=-0.1, yaw=1.2, placement=2)
    g.support = "mixed"
    return g


def move(node, case):
    world = {}
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(WorldState, "/cell/world_state", lambda m: world.update(last=m), qos)
    client = ActionClient(node, MovePart, "/cell/move_part")
    if not client.wait_for_server(timeout_sec=30.0):
        return {"error": "no /cell/move_part"}
    phases = []
    sent = client.send_goal_async(goal_of(case), feedback_callback=lambda f: phases.append(
        (f.feedback.phase, f.feedback.percent)))
    spin_until(node, sent.done, 30)
    handle = sent.result()
    out = {"case": case, "accepted": handle.accepted}
    if case == "cancel":
        spin_until(node, lambda: any(p == "executing" for p, _ in phases), 60)
        canceling = handle.cancel_goal_async()
        spin_until(node, canceling.done, 10)
        out["cancel_return_code"] = canceling.result().return_code
    result = handle.get_result_async()
    spin_until(node, result.done, 120)
    if not result.done():
        out["error"] = "no result within 120 s"
        return out
    r = result.result()
    nan = lambda v: None if math.isnan(v) else v
    out.update({
        "status": r.status,
        "success": r.result.success,
        "outcome": r.result.outcome,
        "reason": r.result.reason,
        "text": r.result.text,
        "position_error": nan(r.result.position_error),
        "angle_error": nan(r.result.angle_error),
        "regrasps": r.result.regrasps,
        "phases": sorted(set(p for p, _ in phases)),
        "top_percent": max([p for _, p in phases], default=0.0),
    })
    # The world after it, a fresh one.
    world.clear()
    spin_until(node, lambda: "last" in world, 5)
    if "last" in world:
        out["world"] = world_of(world["last"])
    return out


def trajectory_goal(node):
    """A 4 s turn of joint_1 by 0.4 rad from where the arm is, as MoveIt would send it."""
    from builtin_interfaces.msg import Duration
    from control_msgs.action import FollowJointTrajectory
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectoryPoint
    seen = {}
    node.create_subscription(JointState, "/joint_states", lambda m: seen.update(q=dict(zip(m.name, m.position))), 10)
    spin_until(node, lambda: "q" in seen, 30)
    goal = FollowJointTrajectory.Goal()
    names = ["joint_%d" % i for i in range(1, 7)]
    goal.trajectory.joint_names = names
    point = JointTrajectoryPoint()
    point.positions = [seen["q"][n] + (0.4 if n == "joint_1" else 0.0) for n in names]
    point.time_from_start = Duration(sec=4)
    goal.trajectory.points = [point]
    client = ActionClient(node, FollowJointTrajectory, "/arm1/joint_trajectory_controller/follow_joint_trajectory")
    client.wait_for_server(timeout_sec=30.0)
    return client, goal


def while_planned(node):
    client, goal = trajectory_goal(node)
    mover = ActionClient(node, MovePart, "/cell/move_part")
    if not mover.wait_for_server(timeout_sec=30.0):
        return {"error": "no /cell/move_part"}
    phases = []
    moving = mover.send_goal_async(goal_of("move"), feedback_callback=lambda f: phases.append(f.feedback.phase))
    spin_until(node, lambda: "queued" in phases, 30)
    following = client.send_goal_async(goal)
    spin_until(node, following.done, 30)
    spin_until(node, moving.done, 30)
    results = [h.result().get_result_async() for h in (following, moving)]
    spin_until(node, lambda: all(r.done() for r in results), 180)
    if not all(r.done() for r in results):
        return {"error": "no results within 180 s"}
    follow, move = (r.result() for r in results)
    return {"case": "while_planned", "follow_status": follow.status, "follow_code": follow.result.error_code,
            "follow_text": follow.result.error_string, "move_status": move.status,
            "move_outcome": move.result.outcome, "move_text": move.result.text,
            "position_error": None if math.isnan(move.result.position_error) else move.result.position_error}


def commands(node):
    client = node.create_client(Command, "/cell/command")
    if not client.wait_for_service(timeout_sec=30.0):
        return {"error": "no /cell/command"}
    answers = []
    for command, arm, percent in [("speed", "arm1", 40.0), ("jump", "arm1", 0.0), ("hold", "arm9", 0.0),
                                  ("speed", "arm1", 100.0)]:
        request = Command.Request(command=command, arm=arm, speed_percent=percent)
        future = client.call_async(request)
        spin_until(node, future.done, 10)
        r = future.result()
        answers.append({"command": command, "arm": arm, "accepted": r.accepted, "message": r.message})
    return {"case": "commands", "answers": answers}


def main():
    case = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node("cell_test_client")
    if case == "commands":
        out = commands(node)
    elif case == "while_planned":
        out = while_planned(node)
    else:
        out = move(node, case)
    print(json.dumps(out))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
