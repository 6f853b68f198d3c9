"""Robot-model parameters (the simulator's true model, the controller's nominal model) -> RobotModel."""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

from ..robots import ROBOT_NAMES, RobotModel, RobotSpec, build_robot
from ..schema import NONNEGATIVE, Field, Interval


class ConfigError(ValueError):
    """An invalid configuration; the message is one line naming the parameter, the value and the rule."""


def robot_fields(default_robot: str, what: str) -> list[Field]:
    """Read-only fields selecting and altering a robot model (``what``: "true" / "nominal")."""
    group = "robot"
    return [
        Field("robot", "string", default_robot,
              f"{what} model: a built-in name ({', '.join(ROBOT_NAMES)}), an example-robot-data name "
              "(ur5, panda, ...) or a .urdf path", read_only=True, group=group),
        Field("robot_description", "string", "",
              f"URDF XML of the {what} model; when set, used instead of robot", read_only=True, group=group),
        Field("joints", "string_array", (),
              "joints, in command order (the model's kinematic order; a subset locks the others at 0); "
              "empty = all the model's joints", read_only=True, group=group),
        Field("robot_params", "string_array", (),
              f"overrides of a built-in robot's parameters as name=value (e.g. m2=0.8) in the {what} model",
              read_only=True, group=group),
        Field("robot_mass_scale", "double", 1.0, f"factor on every mass of the {what} model",
              Interval(0.0, 1e3, lo_open=True), read_only=True, group=group),
        Field("robot_inertia_scale", "double", 1.0,
              f"factor on every mass and rotational inertia of the {what} model",
              Interval(0.0, 1e3, lo_open=True), read_only=True, group=group),
        Field("robot_armature", "double_array", (),
              f"rotor inertia per joint of the {what} model; empty = the model's", NONNEGATIVE,
              unit="kg m^2", read_only=True, group=group),
    ]


def _robot_params(entries: Sequence[str]) -> dict[str, float]:
    params = {}
    for entry in entries:
        key, _, value = (part.strip() for part in entry.partition("="))
        try:
            params[key] = float(value) if key else float("")
        except ValueError:
            raise ConfigError(f"robot_params entry {entry!r} must be name=number (e.g. m2=0.8)") from None
    return params


def build_robot_model(values: Mapping[str, Any]) -> RobotModel:
    """The RobotModel described by the :func:`robot_fields` values (ConfigError on failure)."""
    spec = RobotSpec(
        values["robot_description"] or values["robot"],
        params=_robot_params(values["robot_params"]),
        inertia_scale=values["robot_inertia_scale"],
        mass_scale=values["robot_mass_scale"],
        joints=tuple(values["joints"]) or None,
        armature=tuple(values["robot_armature"]) or None,
    )
    source = "robot_description" if values["robot_description"] else f"robot = {values['robot']!r}"
    try:
        model = build_robot(spec)
    except (ValueError, OSError, RuntimeError) as exc:
        if spec.joints and _builds(dataclasses.replace(spec, joints=None, armature=None)):
            source = f"joints = {list(spec.joints)!r}"  # the model is fine: the joint selection is not
        raise ConfigError(f"{source}: {str(exc).splitlines()[0]}") from None
    if model.nv == 0:
        raise ConfigError(f"{source}: the model has no movable joints")
    return model


def _builds(spec: RobotSpec) -> bool:
    try:
        build_robot(spec)
    except (ValueError, OSError, RuntimeError):
        return False
    return True
