"""Publishers that count what they send, and send serialized bytes on the hot path.

``Output.send_raw(bytes)`` publishes pre-serialized CDR (see :mod:`ptsmc_ros.runtime.cdr`) without
rclpy's message conversion; ``send(msg)`` publishes a message. Both count, so that a node can
report how many messages it published per topic at exit (``ptsmc demo`` compares that with its
bag). ``subscribed`` asks the middleware whether any reader is matched: a node builds and
publishes an optional topic only while it is.
"""
from __future__ import annotations

from typing import Any

from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile


def no_events() -> PublisherEventCallbacks:
    """No QoS-event handlers (rclpy's default: an "incompatible QoS" and an "incompatible type"
    warning, two waitables that the executor re-adds to its wait set at every wake-up). For
    output-only topics: a subscriber asking for incompatible QoS still gets its own warning."""
    return PublisherEventCallbacks(use_default_callbacks=False)


class Output:
    """A counting publisher of ``msg_type`` on ``topic``."""

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile | int, *, events: bool = True) -> None:
        kwargs = {} if events else {"event_callbacks": no_events()}
        self.publisher = node.create_publisher(msg_type, topic, qos, **kwargs)
        self.topic = self.publisher.topic_name
        self._handle = self.publisher.handle
        self.count = 0

    @property
    def subscribed(self) -> bool:
        return self._handle.get_subscription_count() > 0

    def send_raw(self, data: bytes) -> None:
        self._handle.publish_raw(data)
        self.count += 1

    def send(self, msg: Any) -> None:
        self.publisher.publish(msg)
        self.count += 1
