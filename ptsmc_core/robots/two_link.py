"""The paper's two-link planar arm under gravity (Examples 3-5, Section 5).

Point masses m_i at the link tips, rotor inertias I_i on the diagonal of M only (Pinocchio
armature), q1 from the horizontal x axis, q2 relative to link 1, gravity along -y.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from .model import ArrayLike, RobotModel, add_point_mass_link

TWO_LINK_LABEL = "two-link planar arm (point masses + rotor inertia)"


@dataclass(frozen=True)
class TwoLinkParams:
    """Link lengths l_i [m], tip masses m_i [kg], rotor inertias I_i [kg m^2], gravity g [m/s^2]."""

    l1: float = 1.0
    l2: float = 0.8
    m1: float = 0.5
    m2: float = 1.5
    I1: float = 5.0
    I2: float = 5.0
    g: float = 9.8

    def scaled(self, inertia_scale: float = 1.0, mass_scale: float = 1.0) -> TwoLinkParams:
        """Masses times ``inertia_scale * mass_scale``, rotor inertias times ``inertia_scale``."""
        k = inertia_scale * mass_scale
        return replace(
            self, m1=self.m1 * k, m2=self.m2 * k, I1=self.I1 * inertia_scale, I2=self.I2 * inertia_scale
        )


TWO_LINK_TRUE = TwoLinkParams()
TWO_LINK_NOMINAL = TwoLinkParams(m1=0.6, m2=0.8, I1=6.0, I2=6.0)
#: Actuator rating assumed for the two-link arm [N m] (the paper gives none): twice the largest
#: torque Example 3 commands (Table 2: 499 N m). The reproductions of the paper run without a limit.
TWO_LINK_EFFORT_LIMIT = (1000.0, 1000.0)


def build_two_link(
    params: TwoLinkParams = TWO_LINK_TRUE,
    effort_limit: ArrayLike | None = TWO_LINK_EFFORT_LIMIT,
    name: str = "two_link",
) -> RobotModel:
    """Pinocchio model of the two-link arm (reproduces :func:`two_link_closed_form` to ~1e-14);
    ``effort_limit``: per joint [N m], ``None`` = unlimited."""
    p = params
    model = pin.Model()
    model.name = name
    model.gravity.linear = np.array([0.0, -p.g, 0.0])
    origin, along_l1, along_l2 = (0.0, 0.0, 0.0), (p.l1, 0.0, 0.0), (p.l2, 0.0, 0.0)
    add_point_mass_link(model, "universe", pin.JointModelRZ(), origin, "joint1", "link1", p.m1, along_l1)
    add_point_mass_link(model, "link1", pin.JointModelRZ(), along_l1, "joint2", "link2", p.m2, along_l2)
    model.armature = np.array([p.I1, p.I2])
    limit = (np.inf, np.inf) if effort_limit is None else effort_limit
    return RobotModel(model, name, TWO_LINK_LABEL, effort_limit=limit)


def two_link_closed_form(
    params: TwoLinkParams, q: ArrayLike, dq: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(M, C, C dq, G) from the closed form of docs/models.md#two-link-closed-form; a test oracle,
    not used by controllers."""
    p = params
    q1, q2 = q
    dq1, dq2 = dq
    c2 = np.cos(q2)
    m12 = p.m2 * p.l2**2 + p.m2 * p.l1 * p.l2 * c2
    M = np.array(
        [
            [(p.m1 + p.m2) * p.l1**2 + p.m2 * p.l2**2 + 2.0 * p.m2 * p.l1 * p.l2 * c2 + p.I1, m12],
            [m12, p.m2 * p.l2**2 + p.I2],
        ]
    )
    h = p.m2 * p.l1 * p.l2 * np.sin(q2)
    C = np.array([[-h * dq2, -h * (dq1 + dq2)], [h * dq1, 0.0]])
    Cdq = np.array([-h * (2.0 * dq1 * dq2 + dq2**2), h * dq1**2])
    c12 = np.cos(q1 + q2)
    G = np.array([(p.m1 + p.m2) * p.l1 * p.g * np.cos(q1) + p.m2 * p.l2 * p.g * c12, p.m2 * p.l2 * p.g * c12])
    return M, C, Cdq, G
