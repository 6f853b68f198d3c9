"""Build RobotModels from data: model uncertainty is two RobotSpecs of the same robot.

    true, nominal = robot_pair(RobotSpec("two_link"), RobotSpec("two_link_nominal"))
    true, nominal = robot_pair(RobotSpec("ur5"), RobotSpec("ur5", inertia_scale=1.2))
"""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace

from .model import RobotModel
from .rrp import RRP_DEFAULT, RRPParams, build_rrp_a, build_rrp_b
from .two_link import TWO_LINK_NOMINAL, TWO_LINK_TRUE, TwoLinkParams, build_two_link
from .urdf import (
    configure_model,
    example_robot_data_names,
    example_robot_data_urdf,
    from_example_robot_data,
    from_urdf,
)
from .urdf_text import lock_joints, movable_joints, to_urdf

_BUILTINS: dict[str, tuple[TwoLinkParams | RRPParams, Callable[..., RobotModel]]] = {
    "two_link": (TWO_LINK_TRUE, build_two_link),
    "two_link_nominal": (TWO_LINK_NOMINAL, build_two_link),
    "rrp_a": (RRP_DEFAULT, build_rrp_a),
    "rrp_b": (RRP_DEFAULT, build_rrp_b),
}
ROBOT_NAMES: tuple[str, ...] = tuple(_BUILTINS)
"""Built-in robots; "rrp_a" is the default Example 6 stand-in."""


@dataclass(frozen=True)
class RobotSpec:
    """How to build one robot model.

    ``name``: a built-in name (:data:`ROBOT_NAMES`), an example-robot-data name, a .urdf path or a
    URDF XML string. ``params`` overrides fields of a built-in's parameter dataclass (e.g.
    ``{"m1": 0.6}``). ``inertia_scale`` multiplies every mass and rotational inertia (for the
    two-link arm also the rotor inertias I1, I2), ``mass_scale`` the masses only. ``joints`` keeps a
    subset of joints, ``effort_limit`` and ``armature`` (one value per kept joint) override the
    model's; an explicit ``armature`` is used as given (not scaled) and, for the two-link arm,
    replaces I1, I2.
    """

    name: str
    params: dict[str, float] = field(default_factory=dict, hash=False)
    inertia_scale: float = 1.0
    mass_scale: float = 1.0
    joints: tuple[str, ...] | None = None
    effort_limit: tuple[float, ...] | None = None
    armature: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for what in ("inertia_scale", "mass_scale"):
            value = getattr(self, what)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"RobotSpec({self.name!r}): {what} must be a positive number, got {value!r}")
        object.__setattr__(self, "params", dict(self.params))
        if self.joints is not None:
            object.__setattr__(self, "joints", tuple(str(j) for j in self.joints))
        for what in ("effort_limit", "armature"):
            values = getattr(self, what)
            if values is not None:
                object.__setattr__(self, what, tuple(float(v) for v in values))


def _build_builtin(spec: RobotSpec) -> RobotModel:
    base, builder = _BUILTINS[spec.name]
    valid = [f.name for f in fields(base)]
    unknown = sorted(set(spec.params) - set(valid))
    if unknown:
        raise ValueError(f"{spec.name}: unknown params {unknown}; valid params: {valid}")
    params = replace(base, **spec.params).scaled(spec.inertia_scale, spec.mass_scale)
    robot = builder(params, name=spec.name)
    return configure_model(
        robot.model,
        name=spec.name,
        label=robot.label,
        joints=spec.joints,
        armature=spec.armature,
        effort_limit=spec.effort_limit,
    )


def build_robot(spec: RobotSpec | str, **overrides) -> RobotModel:
    """Build the RobotModel described by ``spec``; ``overrides`` replace RobotSpec fields."""
    if isinstance(spec, str):
        spec = RobotSpec(spec, **overrides)
    elif overrides:
        spec = replace(spec, **overrides)
    name = spec.name
    if name in _BUILTINS:
        return _build_builtin(spec)
    if spec.params:
        raise ValueError(
            f"{name!r}: params apply to the built-in robots {list(ROBOT_NAMES)} only; use inertia_scale / mass_scale"
        )
    options = dict(
        armature=spec.armature,
        joints=spec.joints,
        effort_limit=spec.effort_limit,
        inertia_scale=spec.inertia_scale,
        mass_scale=spec.mass_scale,
    )
    if "<robot" in name or name.endswith(".urdf") or os.path.isfile(name):
        return from_urdf(name, **options)
    erd_names = example_robot_data_names()
    if name in erd_names:
        return from_example_robot_data(name, **options)
    close = difflib.get_close_matches(name, [*ROBOT_NAMES, *erd_names], n=3)
    hint = f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""
    raise ValueError(
        f"unknown robot {name!r}{hint}; valid: built-in {', '.join(ROBOT_NAMES)}; any of the "
        f"{len(erd_names)} example-robot-data names (ptsmc_core.robots.example_robot_data_names()); "
        "a .urdf path; or URDF XML"
    )


def robot_description(spec: RobotSpec | str) -> str:
    """The URDF of the robot ``spec`` names, as ROS's ``/robot_description`` carries it.

    A built-in robot: written from its model (:func:`~.urdf_text.to_urdf`; its ``params``
    applied). A URDF string, file or example-robot-data robot: the URDF text itself. In both, a
    ``joints`` subset is part of the description (the other joints are fixed, at 0); the
    spec's ``inertia_scale``, ``mass_scale``, ``armature`` and ``effort_limit`` are not: they
    alter a model built from the description (what a controller reading it applies itself).
    """
    spec = RobotSpec(spec) if isinstance(spec, str) else spec
    plain = replace(spec, inertia_scale=1.0, mass_scale=1.0, armature=None, effort_limit=None)
    if spec.name in _BUILTINS:
        return to_urdf(_build_builtin(plain))
    name = spec.name
    if "<robot" in name:
        text = name
    elif name.endswith(".urdf") or os.path.isfile(name):
        with open(name, errors="replace") as file:
            text = file.read()
    else:
        text = example_robot_data_urdf(name).read_text(errors="replace")
    kept = set(build_robot(plain).joint_names)
    return lock_joints(text, [j for j in movable_joints(text) if j not in kept])


def robot_pair(true_spec: RobotSpec | str, nominal_spec: RobotSpec | str) -> tuple[RobotModel, RobotModel]:
    """(true plant, controller's nominal model); both must have the same number of joints."""
    true_model, nominal_model = build_robot(true_spec), build_robot(nominal_spec)
    if true_model.nv != nominal_model.nv:
        raise ValueError(
            f"true model {true_model.name!r} has nv={true_model.nv}, "
            f"nominal model {nominal_model.name!r} has nv={nominal_model.nv}"
        )
    return true_model, nominal_model
