"""A reference from ``~/joint_trajectory`` (trajectory_msgs/JointTrajectory), checked as
joint_trajectory_controller checks one.

Every controlled joint named once (other names refused), ``time_from_start`` >= 0 and strictly
increasing, finite values, positions within the nominal model's position limits (within
±``UNLIMITED`` for a joint without limits); reordered by name and interpolated by
:class:`~ptsmc_core.references.SampledReference` (positions only: clamped cubic spline; with
velocities: cubic Hermite; with accelerations: quintic), starting at ``header.stamp`` (zero = the
latest state's time); a first point after the
start is joined from the measured state.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from trajectory_msgs.msg import JointTrajectory

from ptsmc_core.references import HoldReference, Reference, SampledReference

#: The range allowed to a joint without position limits [rad or m]: a reference beyond it is an error.
UNLIMITED = 1e4


def _seconds(duration) -> float:
    return duration.sec + duration.nanosec * 1e-9


def trajectory_reference(msg: JointTrajectory, joints: Sequence[str], t_now: float, q_now: np.ndarray | None,
                         dq_now: np.ndarray, limits: tuple[np.ndarray, np.ndarray]) -> Reference:
    """The reference of ``msg`` (ValueError saying what is wrong with it)."""
    joints = list(joints)
    names = list(msg.joint_names)
    if len(set(names)) != len(names) or set(names) != set(joints):
        raise ValueError(f"joint_names {names} must name each of {joints} once")
    order = [names.index(j) for j in joints]
    times = np.array([_seconds(p.time_from_start) for p in msg.points])
    if np.any(np.diff(times) <= 0.0) or times[0] < 0.0:
        raise ValueError(f"time_from_start {times.tolist()} must be >= 0 and strictly increasing")

    def column(field: str) -> np.ndarray | None:
        rows = [getattr(p, field) for p in msg.points]
        if not all(len(r) == len(names) for r in rows):
            if field == "positions" or any(len(r) for r in rows):
                raise ValueError(f"every point needs {len(names)} {field} (or none, except positions)")
            return None
        a = np.asarray(rows, dtype=float)[:, order]
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{field} must be finite")
        return a

    q, dq, ddq = column("positions"), column("velocities"), column("accelerations")
    lower, upper = (np.where(np.isfinite(bound), bound, sign * UNLIMITED) for bound, sign in zip(limits, (-1, 1)))
    outside = (q < lower) | (q > upper)
    if outside.any():
        k, j = np.argwhere(outside)[0]
        raise ValueError(f"point {k}: position {q[k, j]:g} of {joints[j]} is outside its limits "
                         f"[{lower[j]:g}, {upper[j]:g}]")
    if dq is None:
        ddq = None
    stamp = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) * 1e-9  # as a state's time
    start = stamp if stamp > 0.0 else t_now
    t = start + times
    if times[0] > 0.0:  # join from the measured state
        t = np.concatenate(([start], t))
        q = np.vstack((q_now if q_now is not None else q[0], q))
        dq = None if dq is None else np.vstack((dq_now, dq))
        ddq = None if ddq is None else np.vstack((np.zeros(len(joints)), ddq))
    if t.size == 1:
        return HoldReference(q[0])
    return SampledReference(t, q, dq, ddq)
