"""Parameters of the ``sim_robot`` node, declared once (ROS declarations, params files, README).

Disturbances are a list of terms (``disturbance``), summed: each is a paper profile name
(``example3``, ``example5``, ``example6``), ``none``, or a YAML mapping ``kind: {options}`` for
:func:`ptsmc_core.disturbances.make_disturbance` (``sine``, ``step``, ``ramp``, ``noise``) with
optional ``t_start`` / ``duration`` keys that window the term, e.g.
``"sine: {amplitude: [2.0, 1.0], omega: 1.0}"`` or
``"step: {t0: 0.0, value: 5.0, t_start: 1.0, duration: 0.2}"``.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import yaml

from ptsmc_core.disturbances import DISTURBANCE_KINDS, Disturbance, Sum, Window, Zero, make_disturbance
from ptsmc_core.schema import NONNEGATIVE, Field, Interval, Rule, Schema
from ptsmc_ros.parameters import robot_fields

MODES = ("lockstep", "realtime")


def _steps_per_period(v: Mapping[str, Any]) -> float:
    return v["dt_control"] / v["dt_plant"]


def _whole(ratio: float) -> bool:
    return ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * ratio


SIM_SCHEMA = Schema.of(
    [
        *robot_fields("two_link", "true"),
        Field("q0", "double_array", (), "initial joint positions; empty = the model's home configuration",
              unit="rad or m", group="state"),
        Field("dq0", "double_array", (), "initial joint velocities; empty = zeros", unit="rad/s or m/s",
              group="state"),
        Field("mode", "string", "lockstep",
              "lockstep: each step waits for the command computed from the last published state "
              "(deterministic); realtime: wall-clock paced, latest command held",
              choices=MODES, read_only=True, group="timing"),
        Field("dt_plant", "double", 1e-4, "RK4 integration step", Interval(1e-7, 0.1), unit="s",
              read_only=True, group="timing"),
        Field("dt_control", "double", 1e-3,
              "control period: a state is published and a command applied every dt_control (a whole "
              "number of dt_plant steps, torque held in between)", Interval(1e-6, 1.0), unit="s",
              read_only=True, group="timing"),
        Field("real_time_factor", "double", 1.0, "realtime mode: sim seconds per wall second",
              Interval(0.0, 1e3, lo_open=True), group="timing"),
        Field("command_timeout", "double", 1.0,
              "lockstep: wall time to wait for the command of a published state before publishing it "
              "again; realtime: a command older than this (wall time) is replaced by zero effort; "
              "0 = off", NONNEGATIVE, unit="s", group="timing"),
        Field("duration", "double", 0.0, "stop stepping at this sim time (0 = run forever)", NONNEGATIVE,
              unit="s", group="timing"),
        Field("start_paused", "bool", False, "start paused (resume with the ~/pause service)",
              read_only=True, group="timing"),
        Field("effort_limit", "double_array", (),
              "clamp on the applied torque per joint (one value = all joints; .inf = none); "
              "empty = the model's limits", Interval(0.0, None, lo_open=True), unit="N m or N",
              group="actuation"),
        Field("disturbance", "string_array", (),
              "external torque terms, summed: none, example3, example5, example6, or "
              "'kind: {options}' with kind in sine, step, ramp, noise (+ t_start, duration); empty = none",
              group="disturbance"),
    ],
    [
        Rule("dt_control/dt_plant", ("dt_control", "dt_plant"), _steps_per_period, predicate=_whole,
             message="must be a whole number >= 1 (the control period is a number of plant steps)"),
    ],
)


def n_sub(values: Mapping[str, Any]) -> int:
    """Plant steps per control period."""
    return int(round(_steps_per_period(values)))


def _term(spec: str, n: int) -> Disturbance:
    parsed = yaml.safe_load(spec) if spec.strip() else "none"
    if isinstance(parsed, str):
        return make_disturbance(parsed, n)
    if not (isinstance(parsed, dict) and len(parsed) == 1):
        raise ValueError(f"term {spec!r} must be a kind ({', '.join(DISTURBANCE_KINDS)}) or 'kind: {{options}}'")
    (kind, options), = parsed.items()
    options = dict(options or {})
    t_start = float(options.pop("t_start", 0.0))
    duration = float(options.pop("duration", math.inf))
    term = make_disturbance(str(kind), n, **options)
    return term if (t_start, duration) == (0.0, math.inf) else Window(term, t_start, duration)


def make_sim_disturbance(terms: Sequence[str], n: int) -> Disturbance:
    """The sum of the ``disturbance`` terms for ``n`` joints (ValueError naming the bad term)."""
    built = []
    for spec in terms:
        try:
            built.append(_term(spec, n))
        except (ValueError, TypeError, yaml.YAMLError) as exc:
            raise ValueError(f"disturbance term {spec!r}: {str(exc).splitlines()[0]}") from None
    return Sum(*built) if built else Zero(n)
