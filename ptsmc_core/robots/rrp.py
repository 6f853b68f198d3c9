"""Three-DOF RRP stand-ins for the paper's Example 6 (the M, C, G of He, Huang, Ge 2017 are
unavailable).

Stand-in A (the default) is a SCARA-type arm: joints 1-2 revolute about the vertical z axis,
joint 3 a vertical slider, so joints 1-2 feel no gravity. Stand-in B moves in the vertical x-y plane
with the slider along link 2 (slider mass at r = l2 + q3 from joint 2). q3 is a signed offset with
unlimited travel. All masses are point masses.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from .model import ArrayLike, RobotModel, add_point_mass_link

RRP_A_LABEL = "RRP stand-in A (SCARA-type)"
RRP_B_LABEL = "RRP stand-in B (vertical plane)"


@dataclass(frozen=True)
class RRPParams:
    """Link lengths l_i [m], point masses m_i [kg] (m3 = slider), gravity g [m/s^2]."""

    l1: float = 0.3
    l2: float = 0.4
    m1: float = 2.0
    m2: float = 2.0
    m3: float = 1.0
    g: float = 9.8

    def scaled(self, inertia_scale: float = 1.0, mass_scale: float = 1.0) -> RRPParams:
        """All masses times ``inertia_scale * mass_scale`` (point masses have no rotational inertia)."""
        k = inertia_scale * mass_scale
        return replace(self, m1=self.m1 * k, m2=self.m2 * k, m3=self.m3 * k)


RRP_DEFAULT = RRPParams()
#: Actuator rating assumed for the RRP stand-ins [N m, N m, N] (the paper gives none): about three
#: times the largest torques of the Example 6 run (63 / 34 N m, 15 N).
RRP_EFFORT_LIMIT = (200.0, 200.0, 100.0)


def _build_rrp(
    p: RRPParams,
    slider: pin.JointModel,
    gravity: tuple[float, float, float],
    name: str,
    label: str,
    effort_limit: ArrayLike | None,
) -> RobotModel:
    model = pin.Model()
    model.name = name
    model.gravity.linear = np.array(gravity)
    origin, along_l1, along_l2 = (0.0, 0.0, 0.0), (p.l1, 0.0, 0.0), (p.l2, 0.0, 0.0)
    add_point_mass_link(model, "universe", pin.JointModelRZ(), origin, "joint1", "link1", p.m1, along_l1)
    add_point_mass_link(model, "link1", pin.JointModelRZ(), along_l1, "joint2", "link2", p.m2, along_l2)
    add_point_mass_link(model, "link2", slider, along_l2, "joint3", "slider", p.m3, origin)
    return RobotModel(model, name, label, effort_limit=effort_limit if effort_limit is not None else (np.inf,) * 3)


def build_rrp_a(
    params: RRPParams = RRP_DEFAULT, effort_limit: ArrayLike | None = RRP_EFFORT_LIMIT, name: str = "rrp_a"
) -> RobotModel:
    """Stand-in A: RZ, RZ at (l1, 0, 0), PZ at (l2, 0, 0); gravity (0, 0, -g)."""
    return _build_rrp(params, pin.JointModelPZ(), (0.0, 0.0, -params.g), name, RRP_A_LABEL, effort_limit)


def build_rrp_b(
    params: RRPParams = RRP_DEFAULT, effort_limit: ArrayLike | None = RRP_EFFORT_LIMIT, name: str = "rrp_b"
) -> RobotModel:
    """Stand-in B: RZ, RZ at (l1, 0, 0), PX at (l2, 0, 0); gravity (0, -g, 0)."""
    return _build_rrp(params, pin.JointModelPX(), (0.0, -params.g, 0.0), name, RRP_B_LABEL, effort_limit)


def rrp_a_closed_form(
    params: RRPParams, q: ArrayLike, dq: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, C dq, G) of stand-in A; a test oracle."""
    p = params
    _, q2, _ = q
    dq1, dq2, _ = dq
    c2, s2 = np.cos(q2), np.sin(q2)
    m23 = p.m2 + p.m3
    a = p.m1 * p.l1**2 + m23 * (p.l1**2 + p.l2**2)
    b = m23 * p.l1 * p.l2
    d = m23 * p.l2**2
    M = np.array([[a + 2.0 * b * c2, d + b * c2, 0.0], [d + b * c2, d, 0.0], [0.0, 0.0, p.m3]])
    Cdq = np.array([-b * s2 * (2.0 * dq1 * dq2 + dq2**2), b * s2 * dq1**2, 0.0])
    G = np.array([0.0, 0.0, p.m3 * p.g])
    return M, Cdq, G


def rrp_b_closed_form(
    params: RRPParams, q: ArrayLike, dq: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, C dq, G) of stand-in B; a test oracle."""
    p = params
    q1, q2, q3 = q
    dq1, dq2, dq3 = dq
    c1, c2, s2 = np.cos(q1), np.cos(q2), np.sin(q2)
    c12, s12 = np.cos(q1 + q2), np.sin(q1 + q2)
    r = p.l2 + q3
    m11 = (
        p.m1 * p.l1**2
        + p.m2 * (p.l1**2 + p.l2**2 + 2 * p.l1 * p.l2 * c2)
        + p.m3 * (p.l1**2 + r**2 + 2 * p.l1 * r * c2)
    )
    m12 = p.m2 * (p.l2**2 + p.l1 * p.l2 * c2) + p.m3 * (r**2 + p.l1 * r * c2)
    m13 = p.m3 * p.l1 * s2
    m22 = p.m2 * p.l2**2 + p.m3 * r**2
    M = np.array([[m11, m12, m13], [m12, m22, 0.0], [m13, 0.0, p.m3]])
    beta = p.l1 * (p.m2 * p.l2 + p.m3 * r)
    w = dq1 + dq2
    Cdq = np.array(
        [
            -beta * s2 * (2 * dq1 * dq2 + dq2**2) + 2 * p.m3 * (r + p.l1 * c2) * w * dq3,
            beta * s2 * dq1**2 + 2 * p.m3 * r * w * dq3,
            -p.m3 * (r * w**2 + p.l1 * c2 * dq1**2),
        ]
    )
    moment = p.m2 * p.l2 + p.m3 * r
    G = np.array(
        [p.g * ((p.m1 + p.m2 + p.m3) * p.l1 * c1 + moment * c12), p.g * moment * c12, p.g * p.m3 * s12]
    )
    return M, Cdq, G
