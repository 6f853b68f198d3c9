"""RobotModel: the Pinocchio-backed rigid-body model shared by controllers and simulators.

The manipulator dynamics are ``M(q) ddq + C(q, dq) dq + G(q) = tau``. Pinocchio computes every
term (including ``model.armature`` on the diagonal of M); this class only fixes the conventions:
float arrays of shape (nv,) / (nv, nv), a symmetric M, limits where ``np.inf`` = unlimited, and
joint coordinates (one angle per continuous joint, :mod:`.coordinates`) for every ``q``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial

import numpy as np
import pinocchio as pin

from .coordinates import JointCoordinates, is_continuous

_PIN_UNLIMITED = np.finfo(float).max

ArrayLike = Sequence[float] | np.ndarray


def _vec(values: ArrayLike) -> np.ndarray:
    return np.asarray(values, dtype=float)


def _read_only(values: ArrayLike) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.flags.writeable = False
    return array


def _unlimited_as_inf(limits: ArrayLike) -> np.ndarray:
    """Map Pinocchio's "no limit" encodings (0, max double, inf, nan) to np.inf."""
    limits = _vec(limits)
    return np.where(np.isfinite(limits) & (limits > 0.0) & (limits < _PIN_UNLIMITED), limits, np.inf)


def _check_one_dof_joints(model: pin.Model, name: str) -> None:
    bad = [
        f"{model.names[j]!r} ({model.joints[j].shortname()}, nq={model.nqs[j]}, nv={model.nvs[j]})"
        for j in range(1, model.njoints)
        if model.nvs[j] != 1 or (model.nqs[j] != 1 and not is_continuous(model.joints[j]))
    ]
    if bad:
        raise ValueError(
            f"{name}: RobotModel needs one-DOF revolute, continuous or prismatic joints on a fixed base, "
            f"got nq={model.nq}, nv={model.nv}; unsupported joints: {', '.join(bad)}"
        )


def _check_position_limits(lower: np.ndarray, upper: np.ndarray, joint_names: Sequence[str], name: str) -> None:
    """Refuse a NaN bound or lower > upper (lower == upper, e.g. URDF's [0, 0] without <limit>, means unlimited)."""
    for i, joint in enumerate(joint_names):
        lo, hi = float(lower[i]), float(upper[i])
        if np.isnan(lo) or np.isnan(hi) or lo > hi:
            raise ValueError(f"{name}: joint {joint!r} has the position limits [{lo:g}, {hi:g}]: a limit must be a "
                             "number and lower <= upper")


def add_point_mass_link(
    model: pin.Model,
    parent_link: str,
    joint: pin.JointModel,
    offset: Sequence[float],
    joint_name: str,
    link_name: str,
    mass: float,
    lever: Sequence[float],
) -> None:
    """Add ``joint`` at ``offset`` in ``parent_link``'s frame ("universe" for the base), carrying
    a point mass at ``lever`` in the new link ``link_name``.

    Joint and body frames are added too: Pinocchio's frame-based algorithms (e.g.
    ``buildReducedModel``) need them.
    """
    parent_frame = model.getFrameId(parent_link)
    placement = pin.SE3(np.eye(3), _vec(offset))
    joint_id = model.addJoint(model.frames[parent_frame].parentJoint, joint, placement, joint_name)
    joint_frame = model.addJointFrame(joint_id, parent_frame)
    point_mass = pin.Inertia(mass, _vec(lever), np.zeros((3, 3)))
    model.appendBodyToJoint(joint_id, point_mass, pin.SE3.Identity())
    model.addBodyFrame(link_name, joint_id, pin.SE3.Identity(), joint_frame)


def _check_physical(model: pin.Model, name: str, home: np.ndarray, joint_names: Sequence[str],
                    coordinates: JointCoordinates, limits: tuple[np.ndarray, np.ndarray]) -> None:
    """Refuse what no plant can be: non-finite or negative masses, inertias that are not
    positive semi-definite, zero joint axes, negative rotor inertia, or a mass matrix that is not
    positive definite (at the home configuration and at seeded random ones within the limits)."""
    for j in range(1, model.njoints):
        body, link = model.inertias[j], model.names[j]
        inertia = np.asarray(body.inertia, dtype=float)
        if not (np.isfinite(body.mass) and body.mass >= 0.0):
            raise ValueError(f"{name}: the body of joint {link!r} has mass {body.mass!r}: it must be finite and >= 0")
        if not (np.all(np.isfinite(inertia)) and np.all(np.isfinite(body.lever))):
            raise ValueError(f"{name}: the body of joint {link!r} has a non-finite inertia or centre of mass")
        if np.linalg.eigvalsh(0.5 * (inertia + inertia.T))[0] < -1e-12 * max(1.0, np.abs(inertia).max()):
            raise ValueError(f"{name}: the rotational inertia of the body of joint {link!r} is not positive "
                             "semi-definite")
        joint = model.joints[j]
        if joint.shortname() in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            axis = np.asarray(joint.extract().axis, dtype=float)
            if not (np.all(np.isfinite(axis)) and np.linalg.norm(axis) > 0.0):
                raise ValueError(f"{name}: joint {link!r} has the axis {axis.tolist()}: it must be a non-zero vector")
    armature = np.asarray(model.armature, dtype=float)
    if not np.all(np.isfinite(armature) & (armature >= 0.0)):
        raise ValueError(f"{name}: rotor inertia (armature) {armature.tolist()} must be finite and >= 0")
    data = model.createData()
    lower, upper = limits
    with np.errstate(over="ignore", invalid="ignore"):
        bounded = np.isfinite(lower) & np.isfinite(upper) & (lower < upper) & (np.abs(upper - lower) < 1e3)
    rng = np.random.default_rng(0)
    for k in range(5):
        q = home.copy() if k == 0 else np.where(bounded, rng.uniform(np.where(bounded, lower, 0.0),
                                                                     np.where(bounded, upper, 1.0)),
                                                 rng.uniform(-np.pi, np.pi, home.size))
        M = pin.crba(model, data, coordinates.to_pin(q))
        M = np.triu(M) + np.triu(M, 1).T
        try:
            if not np.all(np.isfinite(M)):
                raise np.linalg.LinAlgError
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            weak = [joint_names[i] for i in range(M.shape[0]) if not (M[i, i] > 1e-12)]
            hint = (f": nothing moves with joint(s) {weak} (no mass and no rotor inertia beyond them)" if weak
                    else " (check the masses, inertias and rotor inertias)")
            raise ValueError(f"{name}: the mass matrix M(q) is not positive definite at q = "
                             f"{np.round(q, 4).tolist()}{hint}") from None


class _BoundPin(partial):
    """``pin.<name>(model, data, ...)`` bound to a RobotModel's model and data: a C-level call
    (no Python frame), picklable by re-binding on load."""

    def __reduce__(self):
        return _bound, (self.robot, self.pin_name)


class _BoundInJointCoordinates:
    """``pin.<name>(model, data, to_pin(q), ...)``: the same in joint coordinates (continuous joints)."""

    def __init__(self, robot: RobotModel, name: str) -> None:
        self.robot, self.pin_name = robot, name
        self._fn, self._to_pin = getattr(pin, name), robot.coordinates.to_pin

    def __call__(self, q, *args):
        return self._fn(self.robot.model, self.robot.data, self._to_pin(q), *args)

    def __reduce__(self):
        return _bound, (self.robot, self.pin_name)


def _bound(robot: RobotModel, name: str) -> _BoundPin | _BoundInJointCoordinates:
    if not robot.coordinates.identity:
        return _BoundInJointCoordinates(robot, name)
    fn = _BoundPin(getattr(pin, name), robot.model, robot.data)
    fn.robot, fn.pin_name = robot, name
    return fn


class RobotModel:
    """A fixed-base manipulator with one-DOF joints: a ``pin.Model`` and its own ``pin.Data``.

    The wrapper takes ownership of ``model`` (it is not copied; use :meth:`copy` for an independent
    one). ``effort_limit`` overrides the model's limits and is written back into it; limits that
    are 0 / unlimited in the model are reported as ``np.inf``, and so are position ranges with
    lower == upper (URDF joints without ``<limit>`` load as [0, 0]) and continuous joints; a NaN
    bound or lower > upper is refused. ``joint_names`` defaults to the model's; ``home`` is a
    nominal start configuration in joint coordinates (default: zeros). Every ``q`` argument is in
    joint coordinates (nv values; a continuous joint's angle, see :mod:`.coordinates`).
    """

    def __init__(
        self,
        model: pin.Model,
        name: str,
        label: str | None = None,
        joint_names: Sequence[str] | None = None,
        effort_limit: ArrayLike | None = None,
        home: ArrayLike | None = None,
    ) -> None:
        _check_one_dof_joints(model, name)
        nv = model.nv
        self.model = model
        self.data = model.createData()
        self.coordinates = JointCoordinates(model)
        self.name = name
        self.label = label if label is not None else name
        names = list(model.names)[1:] if joint_names is None else [str(n) for n in joint_names]
        if len(names) != nv:
            raise ValueError(f"{name}: expected {nv} joint names, got {names}")
        self.joint_names = names
        if effort_limit is not None:
            limits = _vec(effort_limit)
            if limits.shape != (nv,) or np.any(~(limits > 0.0)):
                raise ValueError(
                    f"{name}: effort_limit must be {nv} positive values (inf = unlimited), got {effort_limit!r}"
                )
            model.upperEffortLimit = np.minimum(limits, _PIN_UNLIMITED)
            model.lowerEffortLimit = -np.minimum(limits, _PIN_UNLIMITED)
        self._effort_limit = _read_only(_unlimited_as_inf(model.effortLimit))
        self._velocity_limit = _read_only(_unlimited_as_inf(model.velocityLimit))
        lower, upper = self.coordinates.position_limits(model)
        _check_position_limits(lower, upper, names, name)
        unset = lower == upper
        self._position_limits = (
            _read_only(np.where(unset | (lower <= -_PIN_UNLIMITED), -np.inf, lower)),
            _read_only(np.where(unset | (upper >= _PIN_UNLIMITED), np.inf, upper)),
        )
        home_q = np.zeros(nv) if home is None else _vec(home)
        if home_q.shape != (nv,):
            raise ValueError(f"{name}: home must have {nv} values, got {home!r}")
        self._home = _read_only(home_q)
        self._lower = np.tril_indices(nv, -1)
        _check_physical(model, name, home_q, names, self.coordinates, self._position_limits)

    @property
    def nq(self) -> int:
        """Pinocchio's configuration size (nv + one per continuous joint); ``q`` arguments have nv values."""
        return self.model.nq

    def pin_configuration(self, q: ArrayLike) -> np.ndarray:
        """The Pinocchio configuration (nq values) of joint coordinates ``q``."""
        return self.coordinates.to_pin(_vec(q))

    @property
    def continuous(self) -> np.ndarray:
        """Per joint: a continuous joint (its position is an unwrapped angle)."""
        return self.coordinates.continuous.copy()

    @property
    def damping(self) -> np.ndarray:
        """Viscous damping per joint from the URDF ``<dynamics damping>`` [N m s/rad or N s/m] (a copy)."""
        return np.array(self.model.damping, dtype=float)

    @property
    def friction(self) -> np.ndarray:
        """Coulomb friction per joint from the URDF ``<dynamics friction>`` [N m or N] (a copy)."""
        return np.array(self.model.friction, dtype=float)

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def effort_limit(self) -> np.ndarray:
        """Symmetric torque/force bound per joint, ``np.inf`` where unlimited (read-only)."""
        return self._effort_limit

    @property
    def velocity_limit(self) -> np.ndarray:
        """Joint speed bound, ``np.inf`` where unlimited (read-only)."""
        return self._velocity_limit

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) joint bounds, ``-inf`` / ``inf`` where unlimited (read-only)."""
        return self._position_limits

    @property
    def home(self) -> np.ndarray:
        """Nominal start configuration (read-only)."""
        return self._home

    @property
    def joint_units(self) -> list[tuple[str, str]]:
        """(position unit, effort unit) per joint: ("rad", "N m") revolute, ("m", "N") prismatic."""
        units = []
        for j in range(1, self.model.njoints):
            prismatic = self.model.joints[j].shortname().startswith(("JointModelP", "JointModelPrismatic"))
            units.append(("m", "N") if prismatic else ("rad", "N m"))
        return units

    @property
    def armature(self) -> np.ndarray:
        """Rotor inertia added to the diagonal of M (a copy of ``model.armature``)."""
        return np.array(self.model.armature, dtype=float)

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """Joint-space inertia matrix M(q), symmetric, armature included."""
        M = pin.crba(self.model, self.data, self.coordinates.to_pin(_vec(q)))
        M[self._lower] = M.T[self._lower]
        return M

    def nonlinear_effects(self, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """C(q, dq) dq + G(q)."""
        return pin.nonLinearEffects(self.model, self.data, self.coordinates.to_pin(_vec(q)), _vec(dq))

    def gravity(self, q: ArrayLike) -> np.ndarray:
        """Generalized gravity G(q)."""
        return pin.computeGeneralizedGravity(self.model, self.data, self.coordinates.to_pin(_vec(q)))

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """Coriolis matrix C(q, dq), with dM/dt - 2C skew-symmetric."""
        return pin.computeCoriolisMatrix(self.model, self.data, self.coordinates.to_pin(_vec(q)), _vec(dq))

    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """ddq = M^-1 (tau - C dq - G) by the articulated-body algorithm."""
        return pin.aba(self.model, self.data, self.coordinates.to_pin(_vec(q)), _vec(dq), _vec(tau))

    def forward_dynamics_fn(self) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        """``fd(q, dq, tau)`` = :meth:`forward_dynamics` without the argument conversion, for
        inner loops that pass float arrays of shape (nv,) (ABA on this model's own data;
        the result is a new array; picklable)."""
        return _bound(self, "aba")

    def inverse_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> np.ndarray:
        """tau = M ddq + C dq + G by recursive Newton-Euler."""
        return pin.rnea(self.model, self.data, self.coordinates.to_pin(_vec(q)), _vec(dq), _vec(ddq))

    def inverse_dynamics_fn(self) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        """``id(q, dq, ddq)`` = :meth:`inverse_dynamics` without the argument conversion, for
        inner loops that pass float arrays of shape (nv,) (RNEA on this model's own data;
        the result is a new array)."""
        return _bound(self, "rnea")

    def copy(self) -> RobotModel:
        """An independent RobotModel (copied pin.Model, fresh pin.Data)."""
        return self.with_effort_limit(self._effort_limit)

    def with_effort_limit(self, limits: ArrayLike) -> RobotModel:
        """A copy with different effort limits (``np.inf`` = unlimited)."""
        return RobotModel(self.model.copy(), self.name, self.label, self.joint_names, limits, self._home)

    def __repr__(self) -> str:
        return (
            f"RobotModel(name={self.name!r}, label={self.label!r}, nv={self.nv}, "
            f"joints={self.joint_names}, effort_limit={self._effort_limit.tolist()})"
        )
