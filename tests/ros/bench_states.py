"""The latency bench's ROS 2 side (rclpy, Fast DDS).

  bench_states.py listen SECONDS   /joint_states for SECONDS after the first message: prints
                                   {"latency_ns": [received - stamp, ...]}
  bench_states.py talk SECONDS     an rclpy publisher of JointState at 100 Hz, stamped with
                                   the wall clock when sent (the rclpy-to-rclpy baseline)
  bench_states.py goals N          N FollowJointTrajectory goals on arm1 (joint_1 back and
                                   forth by 0.1 rad in 0.5 s): prints {"first_motion_ns": [...]},
                                   each goal's send to the first /joint_states that moves
"""
import json
import sys
import time

import rclpy
from sensor_msgs.msg import JointState

NAMES = ["joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6"]


def spin_until(node, done, timeout):
    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.005)


def listen(node, seconds):
    got = []

    def on_state(msg):
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        got.append(time.time_ns() - stamp)

    node.create_subscription(JointState, "/joint_states", on_state, 10)
    spin_until(node, lambda: len(got) > 0, 60.0)
    got.clear()
    end = time.monotonic() + seconds
    spin_until(node, lambda: time.monotonic() > end, seconds + 1)
    print(json.dumps({"latency_ns": got}))


def talk(node, seconds):
    pub = node.create_publisher(JointState, "/joint_states", 10)
    msg = JointState()
    msg.name = NAMES
    msg.position = [0.0] * 6
    msg.velocity = [0.0] * 6
    end = time.monotonic() + seconds
    nxt = time.monotonic()
    while time.monotonic() < end:
        now = time.time_ns()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
        pub.publish(msg)
        nxt += 0.01
        time.sleep(max(0.0, nxt - time.monotonic()))


def goals(node, n):
    from builtin_interfaces.msg import Duration
    from control_msgs.action import FollowJointTrajectory
    from rclpy.action import ActionClient
    from trajectory_msgs.msg import JointTrajectoryPoint

    state = {}

    def on_state(msg):
        state["q"] = list(msg.position)
        state["moving"] = max(abs(v) for v in msg.velocity) > 1e-6

    node.create_subscription(JointState, "/joint_states", on_state, 10)
    client = ActionClient(node, FollowJointTrajectory, "/arm1/joint_trajectory_controller/follow_joint_trajectory")
    client.wait_for_server(timeout_sec=30.0)
    spin_until(node, lambda: "q" in state, 30.0)
    times = []
    for k in range(n):
        spin_until(node, lambda: not state["moving"], 5.0)
        goal = FollowJointTrajectory.Goal()
        goal.trajectory.joint_names = NAMES
        p = JointTrajectoryPoint()
        q = list(state["q"])
        q[0] += 0.1 if k % 2 == 0 else -0.1
        p.positions = q
        p.time_from_start = Duration(sec=0, nanosec=500_000_000)
        goal.trajectory.points = [p]
        state["moving"] = False
        sent = time.monotonic_ns()
        future = client.send_goal_async(goal)
        spin_until(node, lambda: state["moving"], 10.0)
        times.append(time.monotonic_ns() - sent)
        spin_until(node, future.done, 5.0)
        result = future.result().get_result_async()
        spin_until(node, result.done, 10.0)
    print(json.dumps({"first_motion_ns": times}))


def main():
    rclpy.init()
    node = rclpy.create_node("cell_bench")
    {"listen": listen, "talk": talk, "goals": goals}[sys.argv[1]](node, float(sys.argv[2]) if sys.argv[1] != "goals" else int(sys.argv[2]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
