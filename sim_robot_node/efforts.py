"""Run-time joint efforts, like Gazebo's ApplyJointEffort: ``~/apply_joint_effort``.

A trajectory_msgs/JointTrajectory (JointState has no duration field): ``joint_names`` + per point
``effort`` (added torque); ``header.stamp`` = start on the sim clock (zero = now); point i acts
from the previous point's ``time_from_start`` (0 for the first) to its own, both counted from the
start; a single point with ``time_from_start`` = 0 acts until ``~/reset``; a message without
points clears every run-time effort. Each message becomes one piecewise-constant term (its cost
per evaluation does not grow with its points); at most ``MAX_EFFORT_POINTS`` points per message and
``MAX_EFFORTS`` messages active at once (an ended one is dropped).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from trajectory_msgs.msg import JointTrajectory

from ptsmc_core.disturbances import PiecewiseConstant

MAX_EFFORT_POINTS = 10_000
MAX_EFFORTS = 100


def effort_term(msg: JointTrajectory, joints: Sequence[str], now: float, shift: float) -> PiecewiseConstant | str:
    """The term of ``msg`` (edges ``shift`` early, so that no RK stage time ties with one), or why
    it is refused."""
    joints = list(joints)
    if len(msg.points) > MAX_EFFORT_POINTS:
        return f"{len(msg.points)} points, at most {MAX_EFFORT_POINTS} per message"
    ends = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
    negative = next((k for k, end in enumerate(ends) if end < 0.0), None)
    if negative is not None:
        return f"point {negative}: time_from_start = {ends[negative]:g} s must not be negative"
    bad = any(name not in joints for name in msg.joint_names) or len(set(msg.joint_names)) != len(msg.joint_names) \
        or any(len(p.effort) != len(msg.joint_names) or not np.all(np.isfinite(p.effort)) for p in msg.points)
    if not bad and len(ends) > 1:
        bad = not all(b > a for a, b in zip([0.0, *ends], ends))
    if bad:
        return (f"joint_names must be distinct names from {joints}, each point one finite effort per name, "
                "time_from_start increasing")
    stamp = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) * 1e-9
    start = stamp if stamp > 0.0 else now
    if len(ends) == 1 and ends[0] == 0.0:
        ends = [math.inf]
    columns = [joints.index(name) for name in msg.joint_names]
    efforts = np.zeros((len(msg.points), len(joints)))
    efforts[:, columns] = [list(p.effort) for p in msg.points]
    return PiecewiseConstant([start - shift] + [start + end - shift for end in ends], efforts)
