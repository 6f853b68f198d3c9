"""The two nodes' parameter schemas, declared once (validation, ROS declarations, params files, README).

``CONTROLLER_NODE_SCHEMA``: the nominal model, the law and its gains
(:data:`~ptsmc_core.robot_control.schema.ROBOT_CONTROL_SCHEMA`), the reference, and the
controller's timing and fault policies. ``SIM_SCHEMA``: the true model, the initial state, the
stepping mode and sizes, the effort limit and the disturbance.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..robot_control.schema import ROBOT_CONTROL_SCHEMA
from ..schema import NONNEGATIVE, POSITIVE, Field, Interval, Rule, Schema
from .names import CONTROLLER_NODE, SIM_NODE
from .reference import REFERENCE_FIELDS
from .robot import robot_fields

__all__ = ["CONTROLLER_NODE", "CONTROLLER_NODE_SCHEMA", "MODES", "SIM_NODE", "SIM_SCHEMA", "STALE_OUTPUTS",
           "TIME_JUMP_POLICIES", "n_sub"]

STALE_OUTPUTS = ("zero", "hold", "gravity")
TIME_JUMP_POLICIES = ("reset", "keep")
MODES = ("lockstep", "realtime")

CONTROLLER_NODE_SCHEMA = (
    Schema.of(robot_fields("two_link_nominal", "nominal")) + ROBOT_CONTROL_SCHEMA
    + Schema.of([
        *REFERENCE_FIELDS,
        Field("state_timeout", "double", 0.5,
              "wall time without a new valid joint state after which the stale_output command is sent "
              "(0 = off)", NONNEGATIVE, unit="s", group="timing"),
        Field("stale_output", "string", "zero",
              "command while the joint state is stale: zero effort, hold (the last command) or gravity "
              "(nominal G0(q) at the last position), clamped to effort_limit", choices=STALE_OUTPUTS,
              group="timing"),
        Field("stale_period", "double", 0.0,
              "wall period at which the stale_output command is re-sent while stale (0 = sent once)",
              NONNEGATIVE, unit="s", group="timing"),
        Field("max_time_jump", "double", 0.5,
              "a state stamp more than this after the previous one is a time jump (as is any step "
              "backwards)", POSITIVE, unit="s", group="timing"),
        Field("on_time_jump", "string", "reset",
              "policy on a time jump: reset (integrators and adaptive estimates back to their initial "
              "values) or keep (estimates kept; a step backwards still restarts the reference)",
              choices=TIME_JUMP_POLICIES, group="timing"),
    ])
)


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
              Interval(1e-3, 1e3), group="timing"),
        Field("command_timeout", "double", 1.0,
              "lockstep: wall time to wait for the command of a published state before publishing it "
              "again; realtime: a command older than this (wall time) is replaced by zero effort; "
              "0 = off", NONNEGATIVE, unit="s", group="timing"),
        Field("duration", "double", 0.0, "stop stepping at this sim time (0 = run forever)", NONNEGATIVE,
              unit="s", group="timing"),
        Field("start_paused", "bool", False, "start paused (resume with the ~/pause service)",
              read_only=True, group="timing"),
        Field("effort_limit", "double_array", (),
              "clamp on the applied torque per joint (one value = all joints); empty = the model's limits",
              Interval(0.0, None, lo_open=True), unit="N m or N",
              group="actuation", inf_means="no limit"),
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
