"""``/diagnostics`` for both nodes: one ``DiagnosticStatus`` per node, published at 1 Hz (steady clock).

Values are formatted once here: floats with 6 significant digits (``fmt``), stamps in seconds
with nanosecond resolution and no float noise (``fmt_stamp``), counters as integers.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def no_events() -> PublisherEventCallbacks:
    """No QoS-event handlers (rclpy's default: an "incompatible QoS" and an "incompatible type"
    warning, two waitables that the executor re-adds to its wait set at every wake-up). For
    output-only topics: a subscriber asking for incompatible QoS still gets its own warning."""
    return PublisherEventCallbacks(use_default_callbacks=False)


def fmt(value: Any, digits: int = 6) -> str:
    """A diagnostics value: floats to ``digits`` significant digits, None as empty."""
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def fmt_stamp(t: float | None) -> str:
    """A time in seconds as printed in the stamps' resolution (1 ns), trailing zeros dropped."""
    if t is None:
        return ""
    text = f"{t:.9f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


@dataclass
class Status:
    """What a node reports: level (OK/WARN/ERROR), one-line message, key -> value."""

    level: int
    message: str
    values: dict[str, Any] = field(default_factory=dict)


class DiagnosticsPublisher:
    """Publishes ``report()`` on ``/diagnostics`` as status ``"<node>: <what>"`` every ``period``
    seconds of wall time."""

    def __init__(self, node: Node, what: str, hardware_id: str, report: Callable[[], Status],
                 period: float = 1.0) -> None:
        self._node = node
        self._name = f"{node.get_name()}: {what}"
        self._hardware_id = hardware_id
        self._report = report
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10, event_callbacks=no_events())
        node.create_timer(period, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def publish(self) -> None:
        status = self._report()
        msg = DiagnosticStatus(name=self._name, hardware_id=self._hardware_id, level=status.level,
                               message=status.message,
                               values=[KeyValue(key=k, value=fmt(v)) for k, v in status.values.items()])
        array = DiagnosticArray(status=[msg])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(array)
