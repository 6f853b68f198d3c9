"""``/diagnostics`` for both nodes: one ``DiagnosticStatus`` per node, published at 1 Hz (steady clock).

Values are formatted once here: floats with 6 significant digits (``fmt``), stamps in seconds
with nanosecond resolution and no float noise (``fmt_stamp``), counters as integers.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from ptsmc_ros.runtime.outputs import Output

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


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
    """Publishes ``report(now)`` on ``/diagnostics`` as status ``"<node>: <what>"`` every ``period``
    seconds of wall time, from the node's loop (:meth:`tick`)."""

    def __init__(self, node: Node, what: str, hardware_id: str, report: Callable[[float], Status],
                 period: float = 1.0) -> None:
        self._node = node
        self._name = f"{node.get_name()}: {what}"
        self._hardware_id = hardware_id
        self._report = report
        self._period = period
        self._next = time.monotonic() + period
        self.output = Output(node, DiagnosticArray, "/diagnostics", 10, events=False)

    def tick(self, now: float) -> float:
        """Publish when due; the next deadline."""
        if now >= self._next:
            self._next = max(self._next + self._period, now)
            self.publish(now)
        return self._next

    def publish(self, now: float | None = None) -> None:
        status = self._report(time.monotonic() if now is None else now)
        msg = DiagnosticStatus(name=self._name, hardware_id=self._hardware_id, level=status.level,
                               message=status.message,
                               values=[KeyValue(key=k, value=fmt(v)) for k, v in status.values.items()])
        array = DiagnosticArray(status=[msg])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self.output.send(array)
