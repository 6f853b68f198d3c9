"""Effort commands in, and which of them may step the plant.

Two inputs: the stamped command (sensor_msgs/JointState on ``/effort_controller/commands_stamped``:
effort by joint name, ``header.stamp`` = the stamp of the state it answers, ``frame_id`` "stale" =
answers no state) and the plain one (std_msgs/Float64MultiArray on ``/effort_controller/commands``,
order = ``joints``, as ros2_control's forward command controllers take it). A command with the
wrong joints or length, or a non-finite value, is dropped with the reason.

:class:`CommandGate` is the lockstep rule: the state published last waits for its command. A
stamped command steps the plant only if its stamp is that state's (the first one: a second
controller's answer, a late or repeated one, or an injected one is unmatched and counted, never
applied); the stale output never steps it. Plain commands carry no stamp, so the match cannot be
proven: the first one after the state is taken as its answer, any other is unexpected.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ptsmc_core.scenario.names import STALE_FRAME
from ptsmc_ros.runtime.cdr import JointStateParser, parse_float64_multi_array


@dataclass(frozen=True)
class Command:
    """A valid command: the torque per joint, the stamp it answers (None: plain), stale output?"""

    tau: np.ndarray
    stamp_ns: int | None = None
    stale: bool = False


class CommandInput:
    """Parses and checks commands for the joints ``joints`` (in command order)."""

    def __init__(self, joints: Sequence[str]) -> None:
        self.joints = tuple(joints)
        self.n = len(self.joints)
        self._parser = JointStateParser()
        self._order: tuple[tuple[str, ...], np.ndarray | None] = ((), None)

    def stamped(self, buf: bytes) -> Command | str:
        try:
            sec, nanosec, frame_id, names, _, _, effort = self._parser.parse(buf)
        except ValueError as exc:
            return f"malformed stamped command ({exc})"
        if names != self._order[0]:
            if len(set(names)) != len(names) or set(names) != set(self.joints):
                return f"stamped command names {list(names)}, need each of {list(self.joints)} once"
            self._order = (names, np.array([names.index(j) for j in self.joints], dtype=np.intp))
        if len(effort) != self.n:
            return f"stamped command has {len(effort)} efforts for {self.n} joints"
        tau = np.asarray(effort, dtype=float)[self._order[1]]
        if not np.isfinite(tau).all():
            return f"non-finite values {tau.tolist()}"
        return Command(tau, sec * 1_000_000_000 + nanosec, frame_id == STALE_FRAME)

    def plain(self, buf: bytes) -> Command | str:
        try:
            _, _, data = parse_float64_multi_array(buf)
        except ValueError as exc:
            return f"malformed command ({exc})"
        if data.size != self.n:
            return f"wrong length: {data.size} values, need {self.n} (order {list(self.joints)})"
        tau = np.array(data, dtype=float)
        if not np.isfinite(tau).all():
            return f"non-finite values {tau.tolist()}"
        return Command(tau)


class CommandGate:
    """Lockstep: which command answers the state published last."""

    def __init__(self) -> None:
        self.waiting_for: int | None = None  # stamp [ns] of the state that waits, None: none waits
        self.counts = {"commands_matched": 0, "commands_unmatched": 0, "commands_stale": 0,
                       "commands_unexpected": 0}

    def published(self, stamp_ns: int) -> None:
        self.waiting_for = stamp_ns

    def clear(self) -> None:
        self.waiting_for = None

    def accept(self, command: Command) -> bool:
        """Whether ``command`` steps the plant now (counted either way)."""
        if command.stale:
            self.counts["commands_stale"] += 1
            return False
        if self.waiting_for is None or (command.stamp_ns is not None and command.stamp_ns != self.waiting_for):
            self.counts["commands_unmatched" if command.stamp_ns is not None else "commands_unexpected"] += 1
            return False
        self.waiting_for = None
        self.counts["commands_matched"] += 1
        return True
