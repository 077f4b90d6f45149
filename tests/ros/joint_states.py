"""Listens to /joint_states as a ROS 2 user would (rclpy, Fast DDS) and reports what came.

Usage: joint_states.py SECONDS [TIMEOUT]. Waits up to TIMEOUT s for the first message, then
counts for SECONDS. Prints one JSON line per message ({"stamp_ns", "names", "positions",
"velocities", "received_ns"}), then a summary line {"summary": ...} with the rate and the
type hash the publisher announced.
"""
import json
import sys
import time

import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64


def main():
    seconds = float(sys.argv[1])
    timeout = float(sys.argv[2]) if len(sys.argv) > 2 else 60.0
    rclpy.init()
    node = rclpy.create_node("cell_test_listener")
    got = []
    scaling = []

    def on_state(msg):
        got.append((time.time_ns(), msg))

    node.create_subscription(JointState, "/joint_states", on_state, 10)
    node.create_subscription(Float64, "/arm1/speed_scaling", lambda m: scaling.append(m.data), 10)
    start = time.monotonic()
    while not got and time.monotonic() - start < timeout:
        rclpy.spin_once(node, timeout_sec=0.05)
    if not got:
        print(json.dumps({"summary": {"error": "no /joint_states within %.0f s" % timeout,
                                       "topics": node.get_topic_names_and_types()}}))
        return 1
    # Discovery is over once the first message came: count from there.
    got.clear()
    first = time.monotonic()
    while time.monotonic() - first < seconds:
        rclpy.spin_once(node, timeout_sec=0.01)
    for received, msg in got:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        print(json.dumps({"stamp_ns": stamp, "received_ns": received, "names": list(msg.name),
                          "positions": list(msg.position), "velocities": list(msg.velocity)}))
    infos = node.get_publishers_info_by_topic("/joint_states")
    print(json.dumps({"summary": {
        "count": len(got),
        "rate_hz": len(got) / seconds,
        "speed_scaling": scaling[-1] if scaling else None,
        "publishers": [{"node": i.node_name, "type": i.topic_type,
                        "type_hash": str(i.topic_type_hash)} for i in infos],
    }}))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
