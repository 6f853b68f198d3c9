"""URDF text: a RobotModel written as URDF, the ptsmc extension elements, joints locked in a URDF.

Pinocchio reads URDF but writes none; :func:`to_urdf` writes the kinematic tree of a RobotModel
with one-DOF revolute/prismatic joints: joint placements, axes, limits, damping/friction, and per
link the body's mass, centre of mass and rotational inertia (about the centre of mass, in the joint
frame). URDF has no gravity and no rotor inertia, so two elements in the ``ptsmc`` namespace carry
them (other URDF readers ignore unknown elements; :func:`extension` reads them back):

- ``<ptsmc:gravity xyz="0 0 -9.8"/>`` under ``<robot>``: gravity in the root link's frame
  (URDF readers assume -9.81 along z; the writer turns the model so that its gravity points along
  -z, so RViz and Gazebo show it upright);
- ``<ptsmc:armature value="5.0"/>`` inside a ``<joint>``: rotor inertia on the diagonal of M.

An unlimited effort, speed or travel is written as the largest double (what Pinocchio itself
stores for "no limit"), so it reads back as unlimited.
"""
from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .model import RobotModel

NAMESPACE = "urn:ptsmc"
_PIN_UNLIMITED = np.finfo(float).max
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _num(x: float) -> str:
    """Shortest text that reads back as the same double (unlimited -> +-max double)."""
    x = float(x)
    if math.isinf(x):
        x = math.copysign(_PIN_UNLIMITED, x)
    return repr(x + 0.0)  # -0.0 -> 0.0


def _vec(values) -> str:
    return " ".join(_num(v) for v in values)


def _joint_kind(joint: pin.JointModel, name: str) -> tuple[str, tuple[float, ...]]:
    """(URDF type, axis) of a one-DOF joint."""
    short = joint.shortname()
    for prefix, kind in (("JointModelR", "revolute"), ("JointModelP", "prismatic")):
        if short in (f"{prefix}X", f"{prefix}Y", f"{prefix}Z"):
            return kind, _AXES[short[-1]]
    if short in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        kind = "revolute" if "Revolute" in short else "prismatic"
        return kind, tuple(float(a) for a in joint.extract().axis)
    raise ValueError(f"joint {name!r} ({short}) cannot be written as URDF here (one-DOF revolute/prismatic only)")


def _turn(vector: np.ndarray, to: tuple[float, float, float]) -> np.ndarray:
    """A rotation taking the direction of ``vector`` to the unit vector ``to`` (identity for 0)."""
    norm = float(np.linalg.norm(vector))
    if norm == 0.0:
        return np.eye(3)
    u, target = vector / norm, np.array(to)
    c = float(u @ target)
    if c < -1.0 + 1e-12:  # opposite: half a turn about an axis normal to both
        axis = np.cross(target, (1.0, 0.0, 0.0) if abs(target[0]) < 0.9 else (0.0, 1.0, 0.0))
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    v = np.cross(u, target)
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def _upright(gravity: np.ndarray) -> np.ndarray:
    """A rotation taking the direction of ``gravity`` to -z (identity for zero gravity)."""
    return _turn(gravity, (0.0, 0.0, -1.0))


def _visuals(model: pin.Model, j: int, upright: np.ndarray) -> list[str]:
    """Display only (no effect on the dynamics): a rod from the link's origin to each child joint,
    a ball at the centre of mass."""
    lines = []
    for k in range(j + 1, model.njoints):
        if model.parents[k] != j:
            continue
        offset = np.asarray(model.jointPlacements[k].translation, dtype=float)
        offset = upright @ offset if j == 0 else offset
        length = float(np.linalg.norm(offset))
        if length > 0.0:
            rpy = pin.rpy.matrixToRpy(_turn(np.array([0.0, 0.0, 1.0]), tuple(offset / length)))
            lines += [f'    <visual><origin xyz="{_vec(offset / 2)}" rpy="{_vec(rpy)}"/>',
                      f'      <geometry><cylinder radius="0.02" length="{_num(length)}"/></geometry></visual>']
    if j > 0 and model.inertias[j].mass > 0.0:
        lines += [f'    <visual><origin xyz="{_vec(model.inertias[j].lever)}" rpy="0 0 0"/>',
                  '      <geometry><sphere radius="0.04"/></geometry></visual>']
    return lines


def _link_names(model: pin.Model) -> list[str]:
    """The child link of each joint (index 0: the root link): the body frame on the joint, else
    ``<joint>_link``."""
    names = ["base_link"]
    for j in range(1, model.njoints):
        bodies = [f.name for f in model.frames if f.parentJoint == j and f.type == pin.FrameType.BODY]
        names.append(bodies[0] if bodies else f"{model.names[j]}_link")
    if names.count("base_link") > 1:
        names[0] = f"{model.name or 'robot'}_base"
    return names


def to_urdf(robot: RobotModel) -> str:
    """The URDF of ``robot`` (see the module docstring); reads back through
    ``pinocchio.buildModelFromXML`` (+ :func:`extension`) to the same M, C and G."""
    model = robot.model
    upright = _upright(np.asarray(model.gravity.linear, dtype=float))
    links = _link_names(model)
    lower, upper = robot.position_limits
    lines = ['<?xml version="1.0"?>',
             f'<!-- {robot.label}: written by ptsmc from its model -->',
             f'<robot name="{robot.name}" xmlns:ptsmc="{NAMESPACE}">',
             f'  <ptsmc:gravity xyz="{_vec(upright @ np.asarray(model.gravity.linear, dtype=float))}"/>',
             f'  <link name="{links[0]}">', *_visuals(model, 0, upright), '  </link>']
    for j in range(1, model.njoints):
        name, iv = model.names[j], model.idx_vs[j]
        kind, axis = _joint_kind(model.joints[j], name)
        placement = model.jointPlacements[j]
        rotation, translation = np.asarray(placement.rotation), np.asarray(placement.translation)
        if model.parents[j] == 0:
            rotation, translation = upright @ rotation, upright @ translation
        rpy = pin.rpy.matrixToRpy(rotation)
        body = model.inertias[j]
        inertia = np.asarray(body.inertia, dtype=float)
        lines += [
            f'  <joint name="{name}" type="{kind}">',
            f'    <parent link="{links[model.parents[j]]}"/>',
            f'    <child link="{links[j]}"/>',
            f'    <origin xyz="{_vec(translation)}" rpy="{_vec(rpy)}"/>',
            f'    <axis xyz="{_vec(axis)}"/>',
            f'    <limit effort="{_num(robot.effort_limit[iv])}" velocity="{_num(robot.velocity_limit[iv])}" '
            f'lower="{_num(lower[iv])}" upper="{_num(upper[iv])}"/>',
        ]
        damping, friction = float(model.damping[iv]), float(model.friction[iv])
        if damping or friction:
            lines.append(f'    <dynamics damping="{_num(damping)}" friction="{_num(friction)}"/>')
        if model.armature[iv]:
            lines.append(f'    <ptsmc:armature value="{_num(model.armature[iv])}"/>')
        lines += [
            '  </joint>',
            f'  <link name="{links[j]}">',
            *_visuals(model, j, upright),
            '    <inertial>',
            f'      <origin xyz="{_vec(body.lever)}" rpy="0 0 0"/>',
            f'      <mass value="{_num(body.mass)}"/>',
            f'      <inertia ixx="{_num(inertia[0, 0])}" ixy="{_num(inertia[0, 1])}" ixz="{_num(inertia[0, 2])}" '
            f'iyy="{_num(inertia[1, 1])}" iyz="{_num(inertia[1, 2])}" izz="{_num(inertia[2, 2])}"/>',
            '    </inertial>',
            '  </link>',
        ]
    lines += ["</robot>", ""]
    return "\n".join(lines)


@dataclass(frozen=True)
class Extension:
    """What the ``ptsmc`` elements of a URDF say: gravity (None: not given), armature by joint."""

    gravity: tuple[float, float, float] | None
    armature: dict[str, float]


def _floats(text: str | None, n: int, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in (text or "").split())
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise ValueError(f"URDF: {what} = {text!r} must be {n} finite number(s)")
    return values


def extension(text: str) -> Extension:
    """The ``ptsmc`` elements of the URDF ``text`` (none: gravity None, no armature); ValueError
    if they are malformed (a rotor inertia must be >= 0)."""
    if NAMESPACE not in text:
        return Extension(None, {})
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ValueError(f"URDF: not well-formed XML ({exc})") from None
    gravity = None
    element = root.find(f"{{{NAMESPACE}}}gravity")
    if element is not None:
        gravity = _floats(element.get("xyz"), 3, "ptsmc:gravity xyz")
    armature = {}
    for joint in root.iter("joint"):
        element = joint.find(f"{{{NAMESPACE}}}armature")
        if element is not None:
            value, = _floats(element.get("value"), 1, f"ptsmc:armature of joint {joint.get('name')!r}")
            if value < 0.0:
                raise ValueError(f"URDF: ptsmc:armature of joint {joint.get('name')!r} = {value!r} must be >= 0")
            armature[str(joint.get("name"))] = value
    return Extension(gravity, armature)


def apply_extension(model: pin.Model, ext: Extension) -> None:
    """Set the gravity and the rotor inertias of ``ext`` on ``model`` (joints it has)."""
    if ext.gravity is not None:
        model.gravity.linear = np.array(ext.gravity)
    armature = np.array(model.armature, dtype=float)
    for name, value in ext.armature.items():
        if model.existJointName(name):
            joint = model.getJointId(name)
            if model.nvs[joint] == 1:
                armature[model.idx_vs[joint]] = value
    model.armature = armature


_JOINT_TAG = re.compile(r"<joint\b[^>]*>", re.S)
_ATTR = r"\b{}\s*=\s*(\"[^\"]*\"|'[^']*')"
_MOVABLE = ("revolute", "continuous", "prismatic")


def movable_joints(text: str) -> list[str]:
    """The names of the revolute, continuous and prismatic joints of the URDF ``text``."""
    names = []
    for match in _JOINT_TAG.finditer(text):
        name = re.search(_ATTR.format("name"), match.group(0))
        kind = re.search(_ATTR.format("type"), match.group(0))
        if name is not None and kind is not None and kind.group(1)[1:-1] in _MOVABLE:
            names.append(name.group(1)[1:-1])
    return names


def lock_joints(text: str, locked: Collection[str]) -> str:
    """``text`` with the movable joints named in ``locked`` turned into fixed joints (a fixed joint
    sits at its origin, i.e. at q = 0: where a joint subset locks the others); everything else of
    the text is kept as it is."""
    locked = set(locked)

    def edit(match: re.Match) -> str:
        tag = match.group(0)
        name = re.search(_ATTR.format("name"), tag)
        kind = re.search(_ATTR.format("type"), tag)
        if name is None or kind is None or name.group(1)[1:-1] not in locked or kind.group(1)[1:-1] not in _MOVABLE:
            return tag
        return tag[:kind.start(1)] + '"fixed"' + tag[kind.end(1):]

    return _JOINT_TAG.sub(edit, text)
