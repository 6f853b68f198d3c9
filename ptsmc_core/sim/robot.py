"""Fixed-step closed loop of a manipulator ``M(q) ddq + C dq + G = tau + tau_d(t)``.

The controller runs once per control period ``dt_control`` on the sampled state
``(t_k, q_k, dq_k)`` with the reference sampled at ``t_k``; its torque is clamped to
``±effort_limit`` (when given) and held constant (zero-order hold) while the plant is
advanced by classical RK4 over the period in ``n_sub = dt_control / dt_plant`` sub-steps,
with the disturbance evaluated at the RK stage times.

The ROS sim node reuses exactly this step: :class:`PlantStepper` owns the plant state, the
clamp and the time grid ``t_k = t0 + k dt`` (never accumulated), and :func:`simulate_robot`
is a loop around ``PlantStepper.step``. A lockstep ROS run that feeds the same torques
therefore reproduces an offline run to round-off.

Non-finite states raise :class:`PlantDiverged` (with the time and the last finite state);
``simulate_robot(..., on_diverge="stop")`` instead returns the run up to that point with
``run.metadata["diverged"]`` set.
"""
from __future__ import annotations

import csv
import dataclasses
import json
import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..robot_control.base import RefSample
from ..robots.model import RobotModel

Disturbance = Callable[[float], Any]

#: Signal names logged in their own RobotRun fields (NaN-filled when a controller lacks them).
CORE_SIGNALS = ("s", "s_a", "k")


class PlantDiverged(RuntimeError):
    """The plant state (or the commanded torque) became non-finite.

    ``t``: time of the offending step's start; ``state``: the last finite PlantState;
    ``reason``: what was non-finite.
    """

    def __init__(self, t: float, state: "PlantState | None", reason: str) -> None:
        super().__init__(f"plant diverged at t = {t:.6g} s: {reason}")
        self.t = float(t)
        self.state = state
        self.reason = reason


@dataclass
class PlantState:
    """Plant time, joint positions and joint velocities."""

    t: float
    q: np.ndarray
    dq: np.ndarray

    def copy(self) -> "PlantState":
        return PlantState(float(self.t), np.array(self.q, dtype=float), np.array(self.dq, dtype=float))

    @property
    def finite(self) -> bool:
        return bool(math.isfinite(self.t) and np.all(np.isfinite(self.q)) and np.all(np.isfinite(self.dq)))


def _disturbance_fn(disturbance: Disturbance | None, nv: int) -> Callable[[float], np.ndarray] | None:
    if disturbance is None:
        return None
    if not callable(disturbance):
        raise TypeError(f"disturbance must be callable t -> array of {nv} torques, got {disturbance!r}")

    probe = disturbance(0.0)
    if isinstance(probe, np.ndarray) and probe.dtype == float and probe.shape == (nv,):
        return disturbance  # already the right type: no per-call conversion

    def f(t: float) -> np.ndarray:
        d = np.asarray(disturbance(t), dtype=float)
        if d.shape != (nv,):
            d = np.broadcast_to(d, (nv,))
        return d

    return f


def plant_step(
    plant: RobotModel,
    state: PlantState,
    tau: np.ndarray,
    dt: float,
    disturbance: Disturbance | None = None,
    n_sub: int = 1,
) -> PlantState:
    """Advance the plant by ``dt`` with ``tau`` held constant: ``n_sub`` classical RK4 sub-steps.

    The disturbance ``tau_d(t)`` (callable, or None) is evaluated at the RK stage times
    (t, t + h/2, t + h of each sub-step). Raises :class:`PlantDiverged` when the new state is
    non-finite. The returned time is ``state.t + dt``.
    """
    dist = _disturbance_fn(disturbance, plant.nv)
    return _plant_step(plant.forward_dynamics, state, np.asarray(tau, dtype=float), float(dt), dist, int(n_sub))


#: Up to this many joints the RK4 arithmetic runs on Python floats (cheaper than numpy's
#: per-call overhead on tiny arrays); the formulas below are the same, term for term.
_FLOAT_MAX_JOINTS = 8


def _all_finite(x: np.ndarray) -> bool:
    """``np.isfinite(x).all()`` for a 1-D array, cheaply: a finite sum has finite terms
    (a non-finite sum may be an overflow, hence the exact check then)."""
    return math.isfinite(sum(x.tolist())) or bool(np.isfinite(x).all())


class _RecentValues:
    """``fn(t)`` remembering its last two results by exact time: RK4 evaluates the
    disturbance at a period's end, which is the next period's start (and the logged
    sample's time). Values are copied (``fn`` may reuse a buffer); ``fn`` must be a
    function of t, as disturbances are."""

    __slots__ = ("fn", "t1", "v1", "t2", "v2")

    def __init__(self, fn: Callable[[float], np.ndarray]) -> None:
        self.fn = fn
        self.t1 = self.t2 = None
        self.v1 = self.v2 = None

    def __call__(self, t: float) -> np.ndarray:
        if t == self.t1:
            return self.v1
        if t == self.t2:
            return self.v2
        value = np.array(self.fn(t), dtype=float)
        self.t2, self.v2, self.t1, self.v1 = self.t1, self.v1, t, value
        return value


def _rk4_arrays(fd, t0: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float, dist, n_sub: int):
    half = 0.5 * h
    sixth = h / 6.0
    d_end = None
    for j in range(n_sub):
        t = t0 + j * h
        if dist is None:
            u1 = u2 = u4 = tau
        else:
            u1 = tau + (dist(t) if d_end is None else d_end)
            u2 = tau + dist(t + half)
            d_end = dist(t + h)
            u4 = tau + d_end
        a1 = fd(q, v, u1)
        q2 = q + half * v
        v2 = v + half * a1
        a2 = fd(q2, v2, u2)
        q3 = q + half * v2
        v3 = v + half * a2
        a3 = fd(q3, v3, u2)
        q4 = q + h * v3
        v4 = v + h * a3
        a4 = fd(q4, v4, u4)
        q = q + sixth * (v + 2.0 * (v2 + v3) + v4)
        v = v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
    return q, v


def _rk4_floats(fd, t0: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float, dist, n_sub: int):
    """:func:`_rk4_arrays` element by element on Python floats (bit-identical results)."""
    half = 0.5 * h
    sixth = h / 6.0
    array = np.array
    qs, vs = q.tolist(), v.tolist()
    d_end = None
    for j in range(n_sub):
        t = t0 + j * h
        if dist is None:
            u1 = u2 = u4 = tau
        else:
            u1 = tau + (dist(t) if d_end is None else d_end)
            u2 = tau + dist(t + half)
            d_end = dist(t + h)
            u4 = tau + d_end
        a1 = fd(q, v, u1).tolist()
        q2 = [x + half * y for x, y in zip(qs, vs)]
        v2 = [x + half * y for x, y in zip(vs, a1)]
        a2 = fd(array(q2), array(v2), u2).tolist()
        q3 = [x + half * y for x, y in zip(qs, v2)]
        v3 = [x + half * y for x, y in zip(vs, a2)]
        a3 = fd(array(q3), array(v3), u2).tolist()
        q4 = [x + h * y for x, y in zip(qs, v3)]
        v4 = [x + h * y for x, y in zip(vs, a3)]
        a4 = fd(array(q4), array(v4), u4).tolist()
        qs = [x + sixth * (b + 2.0 * (c + d) + e) for x, b, c, d, e in zip(qs, vs, v2, v3, v4)]
        vs = [x + sixth * (b + 2.0 * (c + d) + e) for x, b, c, d, e in zip(vs, a1, a2, a3, a4)]
        q, v = array(qs), array(vs)
    return q, v


def _plant_step(fd, state: PlantState, tau: np.ndarray, dt: float, dist, n_sub: int) -> PlantState:
    if n_sub < 1:
        raise ValueError(f"n_sub must be >= 1, got {n_sub}")
    q, v = state.q, state.dq
    rk4 = _rk4_floats if q.shape[0] <= _FLOAT_MAX_JOINTS else _rk4_arrays
    q, v = rk4(fd, state.t, q, v, tau, dt / n_sub, dist, n_sub)
    if not (_all_finite(q) and _all_finite(v)):
        raise PlantDiverged(state.t, state, "non-finite joint position/velocity after the RK4 step")
    return PlantState(state.t + dt, q, v)


def _as_limit(effort_limit, nv: int) -> np.ndarray | None:
    if effort_limit is None:
        return None
    lim = np.broadcast_to(np.asarray(effort_limit, dtype=float), (nv,)).copy()
    if np.any(~(lim > 0.0)):
        raise ValueError(f"effort_limit must be positive (inf = unlimited), got {effort_limit!r}")
    return None if np.all(np.isinf(lim)) else lim


class PlantStepper:
    """The plant side of the closed loop: state, effort clamp, fixed time grid.

    ``step(tau)`` clamps ``tau`` to ±effort_limit, holds it for ``dt`` (``n_sub`` RK4
    sub-steps) and returns the new state at ``t0 + k dt``. Shared by :func:`simulate_robot`
    and the ROS sim node so both integrate identically.
    """

    def __init__(
        self,
        plant: RobotModel,
        q0,
        dq0=None,
        *,
        dt: float = 1e-4,
        n_sub: int = 1,
        disturbance: Disturbance | None = None,
        effort_limit=None,
        t0: float = 0.0,
    ) -> None:
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be positive, got {dt!r}")
        self.plant = plant
        self.nv = plant.nv
        self.dt = float(dt)
        self.n_sub = int(n_sub)
        if self.n_sub < 1:
            raise ValueError(f"n_sub must be >= 1, got {n_sub}")
        self.disturbance = disturbance
        dist = _disturbance_fn(disturbance, self.nv)
        self._dist = None if dist is None else _RecentValues(dist)
        self.effort_limit = _as_limit(effort_limit, self.nv)
        self.t0 = float(t0)
        self._fd = plant.forward_dynamics_fn()
        self.n_clamped = 0
        self.reset(q0, dq0)

    def reset(self, q0, dq0=None) -> PlantState:
        q = np.array(q0, dtype=float).reshape(self.nv)
        dq = np.zeros(self.nv) if dq0 is None else np.array(dq0, dtype=float).reshape(self.nv)
        self.k = 0
        self.state = PlantState(self.t0, q, dq)
        self.n_clamped = 0
        return self.state

    @property
    def t(self) -> float:
        return self.state.t

    def disturbance_at(self, t: float) -> np.ndarray:
        return np.zeros(self.nv) if self._dist is None else self._dist(t)

    def clamp(self, tau) -> tuple[np.ndarray, bool]:
        """(tau clamped to ±effort_limit, whether the clamp was active)."""
        tau = np.asarray(tau, dtype=float)
        if self.effort_limit is None:
            return tau, False
        lim = self.effort_limit
        if (np.abs(tau) > lim).any():
            return np.clip(tau, -lim, lim), True
        return tau, False

    def step(self, tau) -> PlantState:
        """Apply ``tau`` (clamped) over one period; returns the new state."""
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (self.nv,):
            raise ValueError(f"tau must have shape ({self.nv},), got {tau.shape}")
        if not _all_finite(tau):
            raise PlantDiverged(self.state.t, self.state, f"non-finite torque command {tau.tolist()}")
        return self._advance(*self.clamp(tau))

    def _advance(self, tau: np.ndarray, clamped: bool) -> PlantState:
        """:meth:`step` after the checks and the clamp (``tau``: the applied torque)."""
        self.n_clamped += clamped
        new = _plant_step(self._fd, self.state, tau, self.dt, self._dist, self.n_sub)
        self.k += 1
        new.t = self.t0 + self.k * self.dt  # exact grid, no accumulated round-off
        self.state = new
        return new


# ----------------------------------------------------------------------------- the log


def _jsonable(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else str(v)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (str, int, bool)) or value is None:
        return value
    return repr(value)


def _versions() -> dict[str, str]:
    out: dict[str, str] = {"numpy": np.__version__}
    try:
        import ptsmc_core

        out["ptsmc"] = getattr(ptsmc_core, "__version__", "unknown")
    except Exception:  # pragma: no cover
        out["ptsmc"] = "unknown"
    try:
        import pinocchio

        out["pinocchio"] = pinocchio.__version__
    except Exception:  # pragma: no cover
        out["pinocchio"] = "unavailable"
    return out


_ARRAY_FIELDS = ("t", "q", "dq", "q_d", "dq_d", "ddq_d", "e", "de", "tau", "tau_cmd", "s", "s_a", "k", "disturbance")


@dataclass
class RobotRun:
    """A logged closed-loop run, one row per logged control sample.

    ``tau`` is the applied torque (after clamping) held over [t_k, t_k + dt_control),
    ``tau_cmd`` the controller's output before the clamp. ``e = q - q_d``, ``de = dq - dq_d``.
    ``s``, ``s_a``, ``k`` come from ``controller.last.signals`` (NaN where absent);
    ``estimates`` holds every ``*_hat`` signal (b0_hat, b1_hat, b2_hat for the adaptive law),
    ``signals`` any other per-joint signal. ``disturbance`` is tau_d(t_k). ``clamped`` and
    ``saturated`` are per-sample flags (effort clamp, controller's numerical caps).
    The last sample is the state at t_end with the torque the controller would apply next.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_d: np.ndarray
    dq_d: np.ndarray
    ddq_d: np.ndarray
    e: np.ndarray
    de: np.ndarray
    tau: np.ndarray
    tau_cmd: np.ndarray
    s: np.ndarray
    s_a: np.ndarray
    k: np.ndarray
    disturbance: np.ndarray
    clamped: np.ndarray
    saturated: np.ndarray
    estimates: dict[str, np.ndarray] = field(default_factory=dict)
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def nv(self) -> int:
        return int(self.q.shape[1])

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    @property
    def dt_log(self) -> float:
        return float(self.metadata.get("dt_log", self.t[1] - self.t[0] if self.t.size > 1 else float("nan")))

    # --------------------------------------------------------------- save / load
    def save(self, path: str | Path) -> Path:
        """Write ``.npz`` (all arrays + JSON metadata) or ``.csv`` (one row per sample)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        suffix = path.suffix.lower()
        if suffix == ".npz":
            arrays = {name: getattr(self, name) for name in _ARRAY_FIELDS}
            arrays["clamped"] = self.clamped
            arrays["saturated"] = self.saturated
            for name, value in self.estimates.items():
                arrays[f"est__{name}"] = value
            for name, value in self.signals.items():
                arrays[f"sig__{name}"] = value
            arrays["metadata"] = np.array(json.dumps(_jsonable(self.metadata)))
            np.savez_compressed(path, **arrays)
        elif suffix == ".csv":
            header, columns = self.columns()
            data = np.column_stack(columns)
            with path.open("w", newline="") as fh:
                writer = csv.writer(fh)
                writer.writerow(header)
                for row in data:
                    writer.writerow([repr(float(x)) for x in row])
        else:
            raise ValueError(f"RobotRun.save: unknown suffix {path.suffix!r} (use .npz or .csv)")
        return path

    def columns(self) -> tuple[list[str], list[np.ndarray]]:
        """CSV column names (t, q_1, q_2, ..., dq_1, ...) and the matching 1-D arrays."""
        n = self.nv
        header, cols = ["t"], [self.t]
        groups: list[tuple[str, np.ndarray]] = [(name, getattr(self, name)) for name in _ARRAY_FIELDS[1:]]
        groups += list(self.estimates.items()) + list(self.signals.items())
        for name, arr in groups:
            for j in range(n):
                header.append(f"{name}_{j + 1}")
                cols.append(arr[:, j])
        header += ["clamped", "saturated"]
        cols += [self.clamped.astype(float), self.saturated.astype(float)]
        return header, cols

    @classmethod
    def load(cls, path: str | Path) -> "RobotRun":
        """Read a run written by ``save(...npz)``."""
        with np.load(Path(path), allow_pickle=False) as z:
            kwargs = {name: z[name] for name in _ARRAY_FIELDS}
            kwargs["clamped"] = z["clamped"]
            kwargs["saturated"] = z["saturated"]
            kwargs["estimates"] = {k[5:]: z[k] for k in z.files if k.startswith("est__")}
            kwargs["signals"] = {k[5:]: z[k] for k in z.files if k.startswith("sig__")}
            kwargs["metadata"] = json.loads(str(z["metadata"]))
        return cls(**kwargs)


# ----------------------------------------------------------------------------- the loop


def _reference_fn(reference) -> Callable[[float], Any]:
    for attr in ("sample", "evaluate"):
        fn = getattr(reference, attr, None)
        if callable(fn):
            return fn
    if callable(reference):
        return reference
    raise TypeError(f"reference must be callable t -> RefSample (or have .sample(t)), got {reference!r}")


def _as_ref(sample, nv: int) -> RefSample:
    if isinstance(sample, RefSample):
        return sample
    if hasattr(sample, "q") and hasattr(sample, "dq"):
        ddq = getattr(sample, "ddq", None)
        return RefSample(
            np.asarray(sample.q, float), np.asarray(sample.dq, float),
            np.zeros(nv) if ddq is None else np.asarray(ddq, float),
        )
    q, dq, ddq = sample
    return RefSample(np.asarray(q, float), np.asarray(dq, float), np.asarray(ddq, float))


def _controller_info(controller) -> dict[str, Any]:
    info: dict[str, Any] = {
        "name": getattr(controller, "name", type(controller).__name__),
        "label": getattr(controller, "label", getattr(controller, "name", type(controller).__name__)),
        "class": type(controller).__name__,
    }
    for attr in ("parameters", "values", "params", "gains"):
        value = getattr(controller, attr, None)
        if value is not None and not callable(value):
            info["parameters"] = _jsonable(value)
            break
        if callable(value) and attr == "parameters":
            try:
                info["parameters"] = _jsonable(value())
                break
            except TypeError:
                pass
    return info


def simulate_robot(
    plant: RobotModel,
    controller,
    reference,
    q0,
    dq0=None,
    t_end: float = 5.0,
    *,
    disturbance: Disturbance | None = None,
    dt_control: float = 1e-4,
    dt_plant: float | None = None,
    effort_limit=None,
    log_every: int = 1,
    progress: Callable[[float], None] | None = None,
    on_diverge: str = "raise",
    metadata: dict[str, Any] | None = None,
    reset_controller: bool = True,
) -> RobotRun:
    """Run the closed loop on [0, t_end] and return the log.

    ``reference(t)`` (or ``reference.sample(t)``) gives a RefSample; ``controller.update(t, q,
    dq, ref)`` the torque; ``disturbance(t)`` the external torque tau_d. ``dt_plant`` (default
    ``dt_control``) must divide ``dt_control``. ``effort_limit`` (scalar or per joint, inf =
    unlimited) clamps the applied torque; clamped samples are flagged. Every ``log_every``-th
    control sample is logged (always including the last). ``progress(fraction)`` is called
    about 100 times. ``on_diverge``: "raise" (PlantDiverged) or "stop" (truncate, flag in
    ``metadata["diverged"]``).
    """
    if on_diverge not in ("raise", "stop"):
        raise ValueError(f"on_diverge must be 'raise' or 'stop', got {on_diverge!r}")
    if not (dt_control > 0.0):
        raise ValueError(f"dt_control must be positive, got {dt_control!r}")
    dt_plant = dt_control if dt_plant is None else float(dt_plant)
    if not (0.0 < dt_plant <= dt_control * (1 + 1e-12)):
        raise ValueError(f"dt_plant must be in (0, dt_control = {dt_control}], got {dt_plant}")
    n_sub = int(round(dt_control / dt_plant))
    if abs(n_sub * dt_plant - dt_control) > 1e-9 * dt_control:
        raise ValueError(f"dt_plant = {dt_plant} must divide dt_control = {dt_control}")
    n_steps = int(round(t_end / dt_control))
    if n_steps < 1 or abs(n_steps * dt_control - t_end) > 1e-6 * dt_control + 1e-12:
        raise ValueError(f"t_end = {t_end} must be a positive multiple of dt_control = {dt_control}")
    log_every = max(1, int(log_every))

    nv = plant.nv
    stepper = PlantStepper(
        plant, q0, dq0, dt=dt_control, n_sub=n_sub, disturbance=disturbance, effort_limit=effort_limit
    )
    if reset_controller and hasattr(controller, "reset"):
        controller.reset()
    ref_fn = _reference_fn(reference)

    log_idx = list(range(0, n_steps + 1, log_every))
    if log_idx[-1] != n_steps:
        log_idx.append(n_steps)
    n_log = len(log_idx)
    def buf() -> np.ndarray:
        return np.full((n_log, nv), np.nan)

    T = np.empty(n_log)
    Q, DQ, QD, DQD, DDQD, TAU, TAUC, DIST = (buf() for _ in range(8))
    sig_bufs: dict[str, np.ndarray] = {name: buf() for name in CORE_SIGNALS}
    CL = np.zeros(n_log, dtype=bool)
    SAT = np.zeros(n_log, dtype=bool)
    next_log = 0
    progress_every = max(1, n_steps // 100)

    diverged = None
    wall0 = _time.perf_counter()
    saturated_any = 0
    k = 0
    while True:
        state = stepper.state
        t = state.t
        ref = _as_ref(ref_fn(t), nv)
        tau_cmd = np.asarray(controller.update(t, state.q, state.dq, ref), dtype=float)
        valid = tau_cmd.shape == (nv,) and _all_finite(tau_cmd)
        tau, clamped = stepper.clamp(tau_cmd) if valid else (tau_cmd, False)
        last = getattr(controller, "last", None)
        sat = bool(getattr(last, "saturated", False)) if last is not None else False
        saturated_any += sat
        if next_log < n_log and log_idx[next_log] == k:
            i = next_log
            T[i] = t
            Q[i] = state.q
            DQ[i] = state.dq
            QD[i] = ref.q
            DQD[i] = ref.dq
            DDQD[i] = ref.ddq
            TAUC[i] = tau_cmd
            TAU[i] = tau
            CL[i] = clamped
            SAT[i] = sat
            if stepper._dist is not None:
                DIST[i] = stepper._dist(t)
            else:
                DIST[i] = 0.0
            if last is not None and last.signals:
                for name, value in last.signals.items():
                    arr = sig_bufs.get(name)
                    if arr is None:
                        v = np.asarray(value, dtype=float)
                        if v.size not in (1, nv):
                            continue
                        arr = sig_bufs[name] = buf()
                    arr[i] = value
            next_log += 1
        if k >= n_steps:
            break
        try:
            if valid:
                stepper._advance(tau, clamped)  # = stepper.step(tau_cmd), checked and clamped above
            else:
                stepper.step(tau_cmd)  # raises
        except PlantDiverged as exc:
            if on_diverge == "raise":
                raise
            diverged = {"t": exc.t, "reason": exc.reason}
            break
        k += 1
        if progress is not None and k % progress_every == 0:
            progress(k / n_steps)
    wall = _time.perf_counter() - wall0
    if progress is not None and diverged is None:
        progress(1.0)

    n_used = next_log
    cut = slice(0, n_used)
    core = {name: sig_bufs.pop(name)[cut] for name in CORE_SIGNALS}
    estimates = {name: arr[cut] for name, arr in sig_bufs.items() if name.endswith("_hat")}
    others = {name: arr[cut] for name, arr in sig_bufs.items() if not name.endswith("_hat")}
    Q, DQ, QD, DQD = Q[cut], DQ[cut], QD[cut], DQD[cut]

    meta: dict[str, Any] = {
        "controller": _controller_info(controller),
        "plant": {"name": plant.name, "label": plant.label, "joint_names": list(plant.joint_names)},
        "nominal": _nominal_info(controller),
        "dt_control": float(dt_control),
        "dt_plant": float(dt_plant),
        "n_sub": n_sub,
        "dt_log": float(dt_control * log_every),
        "log_every": log_every,
        "t_end": float(t_end),
        "q0": np.asarray(q0, float).tolist(),
        "dq0": (np.zeros(nv) if dq0 is None else np.asarray(dq0, float)).tolist(),
        "effort_limit": None if stepper.effort_limit is None else stepper.effort_limit.tolist(),
        "n_clamped_steps": int(stepper.n_clamped),
        "n_saturated_steps": int(saturated_any),
        "integrator": "classical RK4, zero-order hold on tau, disturbance at RK stage times",
        "disturbance": None if disturbance is None else getattr(disturbance, "label", repr(disturbance)),
        "reference": getattr(reference, "label", repr(reference)),
        "wall_time_s": wall,
        "diverged": diverged,
        "versions": _versions(),
    }
    if metadata:
        meta.update(metadata)
    return RobotRun(
        t=T[cut], q=Q, dq=DQ, q_d=QD, dq_d=DQD, ddq_d=DDQD[cut], e=Q - QD, de=DQ - DQD,
        tau=TAU[cut], tau_cmd=TAUC[cut], s=core["s"], s_a=core["s_a"], k=core["k"],
        disturbance=DIST[cut], clamped=CL[cut], saturated=SAT[cut],
        estimates=estimates, signals=others, metadata=meta,
    )


def _nominal_info(controller) -> dict[str, Any] | None:
    for attr in ("nominal", "nominal_model", "model"):
        m = getattr(controller, attr, None)
        if isinstance(m, RobotModel):
            return {"name": m.name, "label": m.label}
    return None
