"""A ROS 2 participant playing another host: run inside a network namespace (``ip netns exec``).

Plain rclpy with the environment it is given (no ptsmc import: no loopback profile). For
``--seconds`` it watches for the node ``--node``, counts ``/joint_states`` messages, tries to set
the node's ``command_timeout`` parameter and publishes a 1e12 N m effort command; prints one JSON
line: {"nodes": [...], "states": n, "param_set": bool, "command_matched": bool}.
"""
import argparse
import json
import time

import rclpy
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--node", default="sim_robot")
    ap.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("peer_probe")
    states = []
    node.create_subscription(JointState, "/joint_states", states.append, 10)
    commands = node.create_publisher(Float64MultiArray, "/effort_controller/commands", 10)
    client = node.create_client(SetParameters, f"/{a.node}/set_parameters")
    seen, future, matched, param_set = set(), None, False, False
    end = time.monotonic() + a.seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        seen.update(node.get_node_names())
        if commands.get_subscription_count() > 0:
            matched = True
            commands.publish(Float64MultiArray(data=[1e12, 1e12]))
        if future is None and client.service_is_ready():
            request = SetParameters.Request()
            request.parameters = [Parameter("command_timeout", Parameter.Type.DOUBLE, 4.2).to_parameter_msg()]
            future = client.call_async(request)
        if future is not None and future.done() and future.result() is not None:
            param_set = bool(future.result().results and future.result().results[0].successful)
        if a.node in seen and states and param_set:
            break
    print(json.dumps({"nodes": sorted(seen - {"peer_probe"}), "states": len(states), "param_set": param_set,
                      "command_matched": matched}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
