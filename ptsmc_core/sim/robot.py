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
from .compiled_plant import CompiledTree, UnsupportedModel, sine_values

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
    rk4 = _integrator(plant, "auto")
    return _plant_step(rk4, state, np.asarray(tau, dtype=float), float(dt), dist, int(n_sub))


ENGINES = ("auto", "compiled", "pinocchio")


def _integrator(plant: RobotModel, engine: str):
    """The RK4 integrator ``rk4(t0, q, v, tau, h, dist, n_sub) -> (q, v)`` for ``engine``:
    "compiled" (:mod:`.compiled_plant`, ABA and RK4 in one numba call), "pinocchio"
    (:func:`_rk4_arrays` around ``pinocchio.aba``), "auto" (compiled when the model is
    supported, else pinocchio)."""
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} must be one of {', '.join(ENGINES)}")
    if engine != "pinocchio":
        try:
            tree = CompiledTree(plant.model)
        except UnsupportedModel:
            if engine == "compiled":
                raise
        else:
            def compiled(t0, q, v, tau, h, dist, n_sub, sines=None):
                if sines is not None or dist is None:  # evaluated inside the compiled step
                    return tree.rk4(q, v, tau, h, n_sub, t0, sines=sines)
                return tree.rk4(q, v, tau, h, n_sub, t0, d=_stage_disturbances(dist, t0, h, n_sub, q.shape[0]))

            compiled.engine = "compiled"
            return compiled
    fd = plant.forward_dynamics_fn()

    def interpreted(t0, q, v, tau, h, dist, n_sub, sines=None):
        d = None if dist is None else _stage_disturbances(dist, t0, h, n_sub, q.shape[0])
        return _rk4_arrays(fd, q, v, tau, h, d, n_sub)

    interpreted.engine = "pinocchio"
    return interpreted


def _stage_disturbances(dist, t0: float, h: float, n_sub: int, nv: int) -> np.ndarray:
    """The disturbance at the RK stage times of ``n_sub`` sub-steps, for either engine: rows t0,
    then t + h/2 and t + h of each sub-step (t = t0 + j h); a sub-step's end is the next one's
    start."""
    half = 0.5 * h
    d = np.empty((2 * n_sub + 1, nv))
    d[0] = dist(t0)
    for j in range(n_sub):
        t = t0 + j * h
        d[2 * j + 1] = dist(t + half)
        d[2 * j + 2] = dist(t + h)
    return d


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


def _rk4_arrays(fd, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float, d: np.ndarray | None, n_sub: int):
    """``n_sub`` classical RK4 steps around ``fd`` with ``tau`` held; ``d``: the disturbance at
    the stage times (:func:`_stage_disturbances`), or None."""
    half = 0.5 * h
    sixth = h / 6.0
    for j in range(n_sub):
        if d is None:
            u1 = u2 = u4 = tau
        else:
            u1 = tau + d[2 * j]
            u2 = tau + d[2 * j + 1]
            u4 = tau + d[2 * j + 2]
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


def _plant_step(rk4, state: PlantState, tau: np.ndarray, dt: float, dist, n_sub: int, sines=None) -> PlantState:
    if n_sub < 1:
        raise ValueError(f"n_sub must be >= 1, got {n_sub}")
    q, v = rk4(state.t, state.q, state.dq, tau, dt / n_sub, dist, n_sub, sines)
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
    and the ROS sim node so both integrate identically. ``engine`` picks the integrator:
    "compiled" (ABA + RK4 in one numba call; equals ``pinocchio.aba`` to ~1e-15), "pinocchio"
    (RK4 around ``pinocchio.aba``, the reference), "auto" (compiled when supported).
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
        engine: str = "auto",
    ) -> None:
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be positive, got {dt!r}")
        self.plant = plant
        self.nv = plant.nv
        self.dt = float(dt)
        self.n_sub = int(n_sub)
        if self.n_sub < 1:
            raise ValueError(f"n_sub must be >= 1, got {n_sub}")
        self.set_disturbance(disturbance)
        self.effort_limit = _as_limit(effort_limit, self.nv)
        self.t0 = float(t0)
        self._rk4 = _integrator(plant, engine)
        self.engine = self._rk4.engine  #: the integrator in use: "compiled" or "pinocchio"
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

    def set_disturbance(self, disturbance: Disturbance | None) -> None:
        """Replace the external torque tau_d(t) (None: none) from the next step on."""
        self.disturbance = disturbance
        dist = _disturbance_fn(disturbance, self.nv)
        self._dist = None if dist is None else _RecentValues(dist)
        table = getattr(disturbance, "sine_table", None)
        table = table() if callable(table) else None
        # a sum of sines is evaluated inside the compiled step (same arithmetic)
        self._sines = table if table is not None and table.shape[2] == self.nv else None

    def disturbance_at(self, t: float) -> np.ndarray:
        return np.zeros(self.nv) if self._dist is None else self._dist(t)

    def disturbance_values(self, times: np.ndarray) -> np.ndarray:
        """tau_d at each of ``times`` as an (m, nv) array (compiled for a sum of sines)."""
        times = np.asarray(times, dtype=float)
        if self._dist is None:
            return np.zeros((times.size, self.nv))
        if self._sines is not None:
            return sine_values(self._sines, times)
        return np.array([self._dist(t) for t in times.tolist()], dtype=float).reshape(-1, self.nv)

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
        new = _plant_step(self._rk4, self.state, tau, self.dt, self._dist, self.n_sub, self._sines)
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
    engine: str = "auto",
) -> RobotRun:
    """Run the closed loop on [0, t_end] and return the log.

    ``reference(t)`` (or ``reference.sample(t)``) gives a RefSample; ``controller.update(t, q,
    dq, ref)`` the torque; ``disturbance(t)`` the external torque tau_d. ``dt_plant`` (default
    ``dt_control``) must divide ``dt_control``. ``effort_limit`` (scalar or per joint, inf =
    unlimited) clamps the applied torque; clamped samples are flagged. Every ``log_every``-th
    control sample is logged (always including the last). ``progress(fraction)`` is called
    about 100 times. ``on_diverge``: "raise" (PlantDiverged) or "stop" (truncate, flag in
    ``metadata["diverged"]``). ``engine``: the plant integrator (see :class:`PlantStepper`):
    "auto" (compiled when the model allows), "compiled" or "pinocchio".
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
        plant, q0, dq0, dt=dt_control, n_sub=n_sub, disturbance=disturbance, effort_limit=effort_limit,
        engine=engine,
    )
    if reset_controller and hasattr(controller, "reset"):
        controller.reset()
    ref_fn = _reference_fn(reference)

    log_idx = list(range(0, n_steps + 1, log_every))
    if log_idx[-1] != n_steps:
        log_idx.append(n_steps)
    n_log = len(log_idx)
    # one tuple per logged sample (t, q, dq, ref, tau_cmd, tau, clamped, saturated, signals),
    # stacked into arrays after the loop: appending references is cheaper than copying rows
    # (states, references and controller outputs are new arrays each step)
    rows: list[tuple] = []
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
            rows.append((t, state.q, state.dq, ref, tau_cmd, tau, clamped, sat,
                         last.signals if last is not None else None))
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

    T = np.array([r[0] for r in rows], dtype=float)
    Q, DQ, TAUC, TAU = (np.array([r[j] for r in rows], dtype=float).reshape(-1, nv) for j in (1, 2, 4, 5))
    QD, DQD, DDQD = (_rows_of([r[3][j] for r in rows], nv) for j in range(3))
    CL = np.array([r[6] for r in rows], dtype=bool)
    SAT = np.array([r[7] for r in rows], dtype=bool)
    DIST = stepper.disturbance_values(T)
    signals = _stack_signals([r[8] for r in rows], nv)
    core = {name: signals.pop(name) for name in CORE_SIGNALS}
    estimates = {name: arr for name, arr in signals.items() if name.endswith("_hat")}
    others = {name: arr for name, arr in signals.items() if not name.endswith("_hat")}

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
        "engine": stepper.engine,
        "disturbance": None if disturbance is None else getattr(disturbance, "label", repr(disturbance)),
        "reference": getattr(reference, "label", repr(reference)),
        "wall_time_s": wall,
        "diverged": diverged,
        "versions": _versions(),
    }
    if metadata:
        meta.update(metadata)
    return RobotRun(
        t=T, q=Q, dq=DQ, q_d=QD, dq_d=DQD, ddq_d=DDQD, e=Q - QD, de=DQ - DQD,
        tau=TAU, tau_cmd=TAUC, s=core["s"], s_a=core["s_a"], k=core["k"],
        disturbance=DIST, clamped=CL, saturated=SAT,
        estimates=estimates, signals=others, metadata=meta,
    )


def _rows_of(values: list[Any], nv: int) -> np.ndarray | None:
    """Per-sample values (each nv long, or anything broadcasting to nv) as (m, nv) floats;
    None when some value does not broadcast."""
    try:
        arr = np.array(values, dtype=float)
        if arr.shape == (len(values), nv):
            return arr
    except ValueError:  # ragged: some values are scalars
        pass
    try:
        return np.array([np.broadcast_to(np.asarray(v, dtype=float), (nv,)) for v in values]).reshape(-1, nv)
    except ValueError:
        return None


def _stack_signals(per_sample: list[dict[str, Any] | None], nv: int) -> dict[str, np.ndarray]:
    """The controllers' per-sample signal dicts as (n_samples, nv) arrays, NaN where a
    sample lacks one; the core signals are always present; signals whose values do not
    broadcast to nv are left out."""
    names = list(CORE_SIGNALS)
    for sig in per_sample:
        if sig:
            names.extend(name for name in sig if name not in names)
    out: dict[str, np.ndarray] = {}
    for name in names:
        values = [None if sig is None else sig.get(name) for sig in per_sample]
        present = [i for i, v in enumerate(values) if v is not None]
        arr = np.full((len(values), nv), np.nan)
        rows = _rows_of([values[i] for i in present], nv) if present else None
        if rows is not None:
            arr[present] = rows
        elif present and name not in CORE_SIGNALS:
            continue
        out[name] = arr
    return out


def _nominal_info(controller) -> dict[str, Any] | None:
    for attr in ("nominal", "nominal_model", "model"):
        m = getattr(controller, attr, None)
        if isinstance(m, RobotModel):
            return {"name": m.name, "label": m.label}
    return None
