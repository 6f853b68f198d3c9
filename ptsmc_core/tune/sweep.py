"""Tc -> commanded peak torque and settling time on a scenario, and the smallest affordable Tc.

One *point* of the sweep is a total predefined time T = Tc1 + Tc2 with the file's split
Tc1 : Tc2 kept; it is simulated on every *case* (the file's initial state and true model, plus
sampled initial errors and mass scalings) with both effort clamps off, so that the commanded
torque is the law's own. A point is *feasible* when the peak |tau_i| over every case and
control step stays <= the limit L_i on every joint (then a clamped run is the same run).
:func:`recommend` sweeps a log-spaced grid, keeps the feasible tail (every larger grid point
feasible) and bisects between its smallest point and the infeasible one below it.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..metrics import TS_TOL, settling_time
from ..robots import RobotModel
from ..scenario import ConfigError, Scenario, SimConfig
from ..sim.loop import simulate_robot

#: The laws that have predefined times (the controller parameter values).
TUNABLE = ("ptsmc", "adaptive")


class TuneError(ValueError):
    """Bad input for the tuner: one line saying what is wrong."""


@dataclass(frozen=True)
class Case:
    """One initial state and true model the recommendation must hold on."""

    q0: np.ndarray
    dq0: np.ndarray
    mass_scale: float
    plant: RobotModel

    def describe(self) -> dict[str, Any]:
        return {"q0": self.q0.tolist(), "dq0": self.dq0.tolist(), "mass_scale": self.mass_scale}


@dataclass
class Point:
    """The sweep at one total predefined time (worst case over the cases)."""

    Tc1: float
    Tc2: float
    tau_max: np.ndarray  #: commanded peak |tau_i| [N m or N]
    settling_time: np.ndarray  #: latest settling time per joint [s] (inf: not settled)
    clamped_share: float  #: largest share of control steps with some |tau_i| > L_i
    feasible: bool
    diverged: bool = False

    @property
    def total(self) -> float:
        return self.Tc1 + self.Tc2

    def as_dict(self) -> dict[str, Any]:
        return {"Tc1": self.Tc1, "Tc2": self.Tc2, "tau_max": self.tau_max.tolist(),
                "settling_time": [None if not math.isfinite(x) else float(x) for x in self.settling_time],
                "clamped_share": self.clamped_share, "feasible": self.feasible, "diverged": self.diverged}


@dataclass
class TuneProblem:
    """A scenario, its effort limits and the cases; :meth:`evaluate` simulates one point."""

    scenario: Scenario
    limit: np.ndarray
    cases: list[Case]
    duration: float = 5.0
    settle_tol: float = TS_TOL
    controller_values: dict[str, Any] = field(default_factory=dict)  #: overrides (e.g. tuned bounds)
    runs: int = 0  #: simulations so far

    @property
    def split(self) -> float:
        """Tc1 / (Tc1 + Tc2) of the file."""
        v = self.scenario.controller.values
        return v["Tc1"] / (v["Tc1"] + v["Tc2"])

    def times(self, total: float) -> tuple[float, float]:
        tc1 = total * self.split
        return tc1, total - tc1

    def horizon(self, total: float) -> float:
        """The run length at T: ``duration``, longer when T needs it to show settling (1.5 T + 1 s),
        a whole number of control periods."""
        dt = self.scenario.sim.dt_control
        return round(max(self.duration, 1.5 * total + 1.0) / dt) * dt

    def evaluate(self, total: float) -> Point:
        """Simulate every case at Tc1 + Tc2 = ``total`` (clamps off) and take the worst."""
        tc1, tc2 = self.times(total)
        config, sim = self.scenario.controller, self.scenario.sim
        values = {**config.values, **self.controller_values, "Tc1": tc1, "Tc2": tc2}
        tau_max = np.zeros(config.n)
        settle = np.zeros(config.n)
        share, diverged = 0.0, False
        t_end = self.horizon(total)
        for case in self.cases:
            controller = config.controller(values)
            controller.set_effort_limit(math.inf)  # the law's own command
            run = simulate_robot(case.plant, controller, config.reference(case.q0, values), case.q0, case.dq0, t_end,
                                 disturbance=sim.disturbance(), dt_control=sim.dt_control,
                                 dt_plant=sim.values["dt_plant"], on_diverge="stop")
            self.runs += 1
            if run.metadata["diverged"] is not None:
                diverged = True
                tau_max[:] = math.inf
                settle[:] = math.inf
                share = 1.0
                continue
            peak = np.abs(run.tau_cmd)
            tau_max = np.maximum(tau_max, peak.max(axis=0))
            settle = np.maximum(settle, np.atleast_1d(settling_time(run.t, run.e, self.settle_tol)))
            share = max(share, float((peak > self.limit).any(axis=1).mean()))
        feasible = (not diverged) and bool(np.all(tau_max <= self.limit))
        return Point(tc1, tc2, tau_max, settle, share, feasible, diverged)


@dataclass
class Recommendation:
    """The smallest feasible point, the swept curve (by total T) and the point at 0.85 T."""

    best: Point
    curve: list[Point]
    below: Point  #: the point at ``margin`` times the recommendation
    margin: float


def make_cases(scenario: Scenario, q0_box: Sequence[float] | None = None,
               mass_scale: tuple[float, float] | None = None, samples: int = 0, seed: int = 0) -> list[Case]:
    """The file's case, then ``samples`` cases with q0 uniform in q0 ± ``q0_box`` (per joint or one
    for all) and the true model's masses scaled by a factor uniform in ``mass_scale``."""
    sim = scenario.sim
    q0, dq0 = sim.initial_state()
    n = sim.n
    box = np.zeros(n) if not q0_box else np.broadcast_to(np.asarray(q0_box, dtype=float), (n,)) \
        if len(q0_box) in (1, n) else None
    if box is None or not np.all(box >= 0.0):
        raise TuneError(f"--q0-box takes one half-width for all joints or one per joint ({n}), all >= 0; "
                        f"got {list(q0_box or [])}")
    lo, hi = mass_scale if mass_scale else (1.0, 1.0)
    if not (0.0 < lo <= hi):
        raise TuneError(f"--mass-scale MIN MAX needs 0 < MIN <= MAX, got {lo} {hi}")
    if samples < 0:
        raise TuneError(f"--samples must be >= 0, got {samples}")
    cases = [Case(q0, dq0, 1.0, sim.plant)]
    rng = np.random.default_rng(seed)
    for _ in range(samples):
        q = q0 + rng.uniform(-1.0, 1.0, n) * box
        scale = float(rng.uniform(lo, hi)) if hi > lo else lo
        cases.append(Case(q, dq0, scale, _scaled_plant(sim, scale)))
    return cases


def _scaled_plant(sim: SimConfig, scale: float) -> RobotModel:
    if scale == 1.0:
        return sim.plant
    try:
        return SimConfig.from_values({**sim.values, "robot_mass_scale": sim.values["robot_mass_scale"] * scale}).plant
    except ConfigError as exc:
        raise TuneError(f"--mass-scale {scale:g}: {exc}") from None


def recommend(problem: TuneProblem, tc_range: tuple[float, float] = (0.05, 20.0), grid: int = 17,
              rel_tol: float = 0.01, margin: float = 0.85,
              progress: Callable[[Point], None] | None = None) -> Recommendation:
    """The smallest T on the feasible tail of a ``grid``-point log-spaced sweep of ``tc_range``,
    refined by bisection to ``rel_tol``; TuneError when even the largest T is infeasible."""
    lo, hi = tc_range
    if not (0.0 < lo < hi):
        raise TuneError(f"--tc-range MIN MAX needs 0 < MIN < MAX, got {lo} {hi}")
    if grid < 2:
        raise TuneError(f"--grid must be >= 2, got {grid}")
    report = progress or (lambda point: None)
    points: dict[float, Point] = {}

    def at(total: float) -> Point:
        if total not in points:
            points[total] = problem.evaluate(total)
            report(points[total])
        return points[total]

    totals = np.geomspace(lo, hi, grid).tolist()
    top = at(totals[-1])
    if not top.feasible:
        worst = int(np.argmax(top.tau_max / problem.limit))
        raise TuneError(
            f"infeasible even at the largest Tc1 + Tc2 = {totals[-1]:g} s: joint {worst + 1} needs "
            f"{top.tau_max[worst]:.4g} > limit {problem.limit[worst]:.4g}"
            + (" (the run diverged)" if top.diverged else "") + "; raise --tc-range MAX or the effort limit")
    for total in reversed(totals[:-1]):  # down the grid to the first infeasible point
        if not at(total).feasible:
            break
    for total in totals:  # the rest of the curve
        at(total)
    tail = totals[-1]
    for total in reversed(totals[:-1]):
        if not points[total].feasible:
            break
        tail = total
    i = totals.index(tail)
    if i > 0:  # bisect (geometrically) between the infeasible grid point and the tail's first
        bad, good = totals[i - 1], tail
        while good / bad > 1.0 + rel_tol:
            mid = math.sqrt(bad * good)
            if at(mid).feasible:
                good = mid
            else:
                bad = mid
        tail = good
    best = points[tail]
    below = at(margin * tail)
    curve = [points[t] for t in sorted(points)]
    return Recommendation(best, curve, below, margin)


def with_bounds(problem: TuneProblem, bounds: dict[str, list[float]]) -> TuneProblem:
    """The problem with the controller's bounds (b0.. or b0_hat_init..) replaced."""
    return replace(problem, controller_values={**problem.controller_values, **bounds})
