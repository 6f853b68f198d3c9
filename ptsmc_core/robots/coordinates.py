"""Joint coordinates: one angle per continuous joint instead of Pinocchio's (cos, sin) pair.

Pinocchio configures a continuous (unbounded revolute) joint, ``JointModelRUBX/Y/Z`` and
``JointModelRevoluteUnboundedUnaligned``, by a unit complex number (nq = 2, nv = 1). Every
RobotModel, controller and plant of this package works in **joint coordinates** instead: one
number per degree of freedom (nq = nv), the continuous joint's entry being its angle θ, with
(cos θ, sin θ) handed to Pinocchio. The angle is integrated like any revolute joint's, so it is
unwrapped (it accumulates across ±π: two turns read 4π) and M(q), C, G are functions of it.
:class:`JointCoordinates` converts between the two.
"""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

#: Pinocchio's continuous joints: one DOF, configured by (cos, sin)
CONTINUOUS_JOINTS = ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned")
_PIN_UNLIMITED = np.finfo(float).max


def is_continuous(joint) -> bool:
    return joint.shortname() in CONTINUOUS_JOINTS


def joint_axis(joint) -> np.ndarray:
    """The 6-vector motion subspace S (linear; angular) of a one-DOF joint."""
    data = joint.createData()
    q = np.zeros(joint.nq)
    if joint.nq == 2:
        q[0] = 1.0  # (cos 0, sin 0)
    joint.calc(data, q, np.ones(1))
    return np.asarray(data.S, dtype=float).ravel()


class JointCoordinates:
    """The map between joint coordinates (nv values) and Pinocchio configurations (nq values)."""

    def __init__(self, model: pin.Model) -> None:
        self.nq, self.nv = model.nq, model.nv
        plain_q, plain_v, rub_q, rub_v = [], [], [], []
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if is_continuous(joint):
                rub_q.append(joint.idx_q)
                rub_v.append(joint.idx_v)
            else:
                plain_q.extend(range(joint.idx_q, joint.idx_q + joint.nq))
                plain_v.extend(range(joint.idx_v, joint.idx_v + joint.nv))
        self.identity = not rub_q
        self._plain_q, self._plain_v = np.array(plain_q, dtype=np.intp), np.array(plain_v, dtype=np.intp)
        self._rub_q, self._rub_v = np.array(rub_q, dtype=np.intp), np.array(rub_v, dtype=np.intp)
        self.continuous = np.zeros(self.nv, dtype=bool)  #: per DOF: a continuous joint
        self.continuous[self._rub_v] = True

    def to_pin(self, q: np.ndarray) -> np.ndarray:
        """Joint coordinates -> a Pinocchio configuration (``q`` itself when there is no continuous joint)."""
        if self.identity:
            return q
        out = np.empty(self.nq)
        out[self._plain_q] = q[self._plain_v]
        angles = q[self._rub_v]
        out[self._rub_q] = np.cos(angles)
        out[self._rub_q + 1] = np.sin(angles)
        return out

    def from_pin(self, q_pin: np.ndarray) -> np.ndarray:
        """A Pinocchio configuration -> joint coordinates (continuous joints: atan2(sin, cos) in (-pi, pi])."""
        q_pin = np.asarray(q_pin, dtype=float)
        if self.identity:
            return q_pin.copy()
        out = np.empty(self.nv)
        out[self._plain_v] = q_pin[self._plain_q]
        out[self._rub_v] = [math.atan2(q_pin[i + 1], q_pin[i]) for i in self._rub_q.tolist()]
        return out

    def position_limits(self, model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) per DOF as Pinocchio stores them (continuous joints: -max, max double)."""
        lower, upper = np.full(self.nv, -_PIN_UNLIMITED), np.full(self.nv, _PIN_UNLIMITED)
        lower[self._plain_v] = np.asarray(model.lowerPositionLimit, dtype=float)[self._plain_q]
        upper[self._plain_v] = np.asarray(model.upperPositionLimit, dtype=float)[self._plain_q]
        return lower, upper
