"""The nominal model from a topic: the first URDF on ``robot_description_topic``.

The controller waits for it at start-up (``robot_description_timeout``, wall time) with a
subscription as RViz takes robot_state_publisher's description (reliable, transient local, depth
1): a publisher that started earlier still delivers its message. A missing message or an invalid
name is a :class:`~ptsmc_core.scenario.ConfigError` (one line, status 2); what the URDF says is
checked where the model is built.
"""
from __future__ import annotations

import time

from rclpy.exceptions import InvalidTopicNameException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from ptsmc_core.scenario import ConfigError

DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)


def wait_for_description(node: Node, topic: str, timeout: float) -> str:
    """The ``data`` of the first ``std_msgs/String`` on ``topic`` within ``timeout`` seconds."""
    from rclpy.executors import SingleThreadedExecutor

    received: list[str] = []
    try:
        sub = node.create_subscription(String, topic, lambda msg: received.append(msg.data), DESCRIPTION_QOS)
    except InvalidTopicNameException as exc:
        raise ConfigError(f"robot_description_topic = {topic!r} is not a valid topic name: "
                          f"{str(exc).splitlines()[0]}") from None
    name = sub.topic_name
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + timeout
    try:
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=min(0.05, max(deadline - time.monotonic(), 0.0)))
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0.1)
        node.destroy_subscription(sub)
    if not received:
        raise ConfigError(f"robot_description_topic = {name!r}: no message within "
                          f"robot_description_timeout = {timeout:g} s (is its publisher, e.g. sim_robot_node, "
                          "running?)")
    return received[0]
