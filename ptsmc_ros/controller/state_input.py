"""Joint states in: serialized ``/joint_states`` (or a message) -> the controlled joints' state.

Mapped by joint name (extra joints ignored); refused, with the reason, when a controlled joint is
missing or named twice, when position/velocity/effort are not one per name (an empty velocity
included), when a controlled position or velocity is not finite, or when the stamp is negative. The bytes path
(:meth:`StateInput.from_bytes`, the node's) and the message path (:meth:`StateInput.from_message`,
rclpy's deserialized message) apply the same checks and give bit-identical states. The name
layouts seen last are cached (at most ``LAYOUTS``, so that a stream of messages with changing names
cannot grow the node).
"""
from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ptsmc_ros.runtime.cdr import JointStateParser

#: Name layouts (tuples of names) remembered with their joint indices.
LAYOUTS = 8


@dataclass(frozen=True)
class State:
    """One joint state of the controlled joints: stamp [ns], time [s], q, dq."""

    stamp_ns: int
    q: np.ndarray
    dq: np.ndarray

    @property
    def t(self) -> float:
        return self.stamp_ns * 1e-9

    @property
    def sec_nanosec(self) -> tuple[int, int]:
        return divmod(self.stamp_ns, 1_000_000_000)


class StateInput:
    """The checks and the name mapping of the controller's joint-state input."""

    def __init__(self, joints: Sequence[str]) -> None:
        self.joints = tuple(joints)
        self._parser = JointStateParser()
        self._layouts: OrderedDict[tuple[str, ...], np.ndarray | str] = OrderedDict()

    def _indices(self, names: tuple[str, ...]) -> np.ndarray | str:
        """Where each controlled joint is in ``names``, or why the names are unusable."""
        found = self._layouts.get(names)
        if found is None:
            where: dict[str, int] = {}
            for i, name in enumerate(names):
                where.setdefault(name, i)
            seen: set[str] = set()
            duplicate = sorted({name for name in names if name in seen or seen.add(name)})
            missing = [j for j in self.joints if j not in where]
            if duplicate:
                found = f"duplicate joint names {duplicate}"
            elif missing:
                shown = list(names) if len(names) <= 16 else [*names[:16], f"... ({len(names)} names)"]
                found = f"missing joints {missing} (names {shown})"
            else:
                found = np.array([where[j] for j in self.joints], dtype=np.intp)
            if len(self._layouts) >= LAYOUTS:
                self._layouts.popitem(last=False)
            self._layouts[names] = found
        else:
            self._layouts.move_to_end(names)
        return found

    def _state(self, sec: int, nanosec: int, names: tuple[str, ...], position, velocity, effort) -> State | str:
        if sec < 0:
            return f"negative stamp ({sec} s)"
        idx = self._indices(names)
        if isinstance(idx, str):
            return idx
        n = len(names)
        if len(position) != n:
            return f"{len(position)} positions for {n} names"
        if len(velocity) != n:
            return "empty velocity" if not len(velocity) else f"{len(velocity)} velocities for {n} names"
        if len(effort) not in (0, n):
            return f"{len(effort)} efforts for {n} names"
        q = np.asarray(position, dtype=float)[idx]
        dq = np.asarray(velocity, dtype=float)[idx]
        if not (np.isfinite(q).all() and np.isfinite(dq).all()):
            return "non-finite position or velocity"
        return State(sec * 1_000_000_000 + nanosec, q, dq)

    def from_bytes(self, buf: bytes) -> State | str:
        """A serialized sensor_msgs/JointState (CDR) -> State, or the reason it is refused."""
        try:
            sec, nanosec, _, names, position, velocity, effort = self._parser.parse(buf)
        except ValueError as exc:
            return f"malformed message ({exc})"
        return self._state(sec, nanosec, names, position, velocity, effort)

    def from_message(self, msg) -> State | str:
        """A sensor_msgs/JointState message -> State, or the reason it is refused."""
        stamp = msg.header.stamp
        return self._state(stamp.sec, stamp.nanosec, tuple(msg.name), msg.position, msg.velocity, msg.effort)
