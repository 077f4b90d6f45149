"""A FollowJointTrajectory client as MoveIt's controller manager is one (rclpy, Fast DDS).

Usage: follow.py CASE [NAMESPACE]. CASE is one of
  move        joint_1 and joint_3 through three points (names in another order)
  unknown     a goal that names joint_7
  past_limit  a point past joint_1's limit
  far_first   a first point at 0 s far from where the arm is
  cancel      a 6 s move of joint_1, cancelled after 1.5 s
  topic       the `move` trajectory on the joint_trajectory topic (no result)
  while_task  `move`, sent as soon as the arm is seen moving (a cell task runs)
  vanish      the `cancel` move, and the client leaves 1.5 s into it without a word
Prints one JSON line: the goal's status (4 succeeded, 5 canceled, 6 aborted), its error
code and text, feedback messages seen, and the arm's joint state before and after.
"""
import json
import sys
import time

import rclpy
from rclpy.action import ActionClient
from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NAMES = ["joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6"]


class Arm:
    def __init__(self, node):
        self.node = node
        self.state = None
        node.create_subscription(JointState, "/joint_states", self.on_state, 10)

    def on_state(self, msg):
        self.state = dict(zip(msg.name, msg.position)), dict(zip(msg.name, msg.velocity))

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.01)

    def wait_state(self, timeout=60.0):
        end = time.monotonic() + timeout
        while self.state is None and time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.05)
        return self.state


def point(positions, seconds):
    p = JointTrajectoryPoint()
    p.positions = [float(x) for x in positions]
    p.time_from_start = Duration(sec=int(seconds), nanosec=int(round((seconds % 1) * 1e9)))
    return p


def trajectory(case, at):
    t = JointTrajectory()
    order = ["joint_3", "joint_1", "joint_2", "joint_6", "joint_5", "joint_4"]
    t.joint_names = list(order)
    q = [at[n] for n in order]
    if case in ("move", "topic", "while_task"):
        # joint_3 (first here) and joint_1 (second): out and back a little.
        steps = [(0.10, -0.15, 1.0), (0.20, -0.30, 2.0), (0.15, -0.20, 3.0)]
        for d3, d1, s in steps:
            p = list(q)
            p[0] += d3
            p[1] += d1
            t.points.append(point(p, s))
    elif case == "unknown":
        t.joint_names[5] = "joint_7"
        t.points.append(point(q, 1.0))
    elif case == "past_limit":
        p = list(q)
        p[1] = 3.5  # joint_1 turns +-180 degrees
        t.points.append(point(p, 4.0))
    elif case == "far_first":
        p = list(q)
        p[1] += 0.5
        t.points.append(point(p, 0.0))
        p2 = list(p)
        p2[1] += 0.1
        t.points.append(point(p2, 1.0))
    elif case in ("cancel", "vanish"):
        p = list(q)
        p[1] += 1.2
        t.points.append(point(p, 6.0))
    return t


def main():
    case = sys.argv[1]
    ns = sys.argv[2] if len(sys.argv) > 2 else "/arm1/joint_trajectory_controller"
    rclpy.init()
    node = rclpy.create_node("cell_test_follow")
    arm = Arm(node)
    if arm.wait_state() is None:
        print(json.dumps({"error": "no /joint_states"}))
        return 1
    if case == "while_task":
        end = time.monotonic() + 60
        while max(abs(v) for v in arm.state[1].values()) < 0.01 and time.monotonic() < end:
            arm.spin_for(0.01)
    before = arm.state
    goal = FollowJointTrajectory.Goal()
    goal.trajectory = trajectory(case, before[0])
    out = {"case": case, "before": before[0], "goal": [list(p.positions) for p in goal.trajectory.points],
           "goal_names": list(goal.trajectory.joint_names)}
    if case == "topic":
        pub = node.create_publisher(JointTrajectory, ns + "/joint_trajectory", 10)
        end = time.monotonic() + 30
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            arm.spin_for(0.05)
        # This side sees the face's reader before the face has matched this writer: a
        # sample sent at once waits for the next heartbeat (3 s) to be repaired. Settle.
        arm.spin_for(1.0)
        pub.publish(goal.trajectory)
        # Until the arm has moved and stands again.
        moved, end = False, time.monotonic() + 15
        while time.monotonic() < end:
            arm.spin_for(0.05)
            speed = max(abs(v) for v in arm.state[1].values())
            moved = moved or speed > 1e-3
            if moved and speed < 1e-9:
                break
        out["after"], out["after_velocity"] = arm.state
        print(json.dumps(out))
        return 0
    client = ActionClient(node, FollowJointTrajectory, ns + "/follow_joint_trajectory")
    if not client.wait_for_server(timeout_sec=30.0):
        print(json.dumps({"error": "no action server at " + ns}))
        return 1
    feedback = []
    sent = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback.index))
    while not sent.done():
        rclpy.spin_once(node, timeout_sec=0.01)
    handle = sent.result()
    out["accepted"] = handle.accepted
    if not handle.accepted:
        print(json.dumps(out))
        return 0
    if case == "vanish":
        arm.spin_for(1.5)
        out["at_exit"] = arm.state[0]
        print(json.dumps(out))
        node.destroy_node()
        rclpy.shutdown()
        return 0
    if case == "cancel":
        arm.spin_for(1.5)
        out["at_cancel"] = arm.state[0]
        canceling = handle.cancel_goal_async()
        while not canceling.done():
            rclpy.spin_once(node, timeout_sec=0.01)
        out["cancel_return_code"] = canceling.result().return_code
    result = handle.get_result_async()
    end = time.monotonic() + 60
    while not result.done() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
    r = result.result()
    out["status"] = r.status
    out["error_code"] = r.result.error_code
    out["error_string"] = r.result.error_string
    out["feedback"] = len(feedback)
    out["feedback_indices"] = sorted(set(feedback))
    arm.spin_for(0.5)
    out["after"], out["after_velocity"] = arm.state
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
