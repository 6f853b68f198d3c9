"""Glue from a declarative :class:`ptsmc_core.schema.Schema` to rclpy parameters.

:class:`SchemaParameters` declares every field with a ``ParameterDescriptor`` (description with
unit and rules, closed ranges, read-only, static typing), validates the startup values, and
guards every later set with the schema: the field's own check, then the cross-field rules on
the merged candidate set (current values + proposed ones).

Coupled rules and one-at-a-time sets. ``set_parameters`` (``ptsmc param set``) applies each
parameter separately, so every intermediate state must satisfy every rule; a set that breaks a
coupled rule (e.g. ``3/2 < beta2*q2 < 2``) is rejected with a reason that names the rule and
tells the user to change the parameters together with ``set_parameters_atomically`` or to
change the other parameter first. Single sets work whenever an order keeps every intermediate
state valid (e.g. (beta2, q2) = (1, 1.6) -> (1.1, 1.6) -> (1.1, 1.7)); a jump such as
(1, 1.6) -> (1.9, 0.9) is invalid half-way in either order and needs the atomic service, which
checks the rules once, on the whole candidate set.

After every successful set the typed snapshot (:attr:`SchemaParameters.values`, the schema's
coerced values) is rebuilt and :attr:`SchemaParameters.version` increments; nodes compare the
version at the start of their next update and re-apply the snapshot, like
joint_trajectory_controller's parameter-struct refresh.

Empty arrays: rclpy cannot infer a type from ``[]`` and the params-file parser reads ``[]``
as "not set", so an array field with an empty default is declared statically typed without a
value, and an array parameter that is "not set" reads as ``()``.
"""
from __future__ import annotations

import dataclasses
import difflib
import json
import math
import os
import re
import signal
import sys
import threading
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Mapping, NoReturn, Sequence

import yaml
from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult)
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.logging import LoggingSeverity, get_logger_level, set_logger_level
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.signals import SignalHandlerOptions

from ptsmc_core.robots import ROBOT_NAMES, RobotModel, RobotSpec, build_robot
from ptsmc_core.schema import NONNEGATIVE, Field, Interval, Rule, Schema

ROS_TYPES = {
    "double": Parameter.Type.DOUBLE,
    "integer": Parameter.Type.INTEGER,
    "bool": Parameter.Type.BOOL,
    "string": Parameter.Type.STRING,
    "double_array": Parameter.Type.DOUBLE_ARRAY,
    "string_array": Parameter.Type.STRING_ARRAY,
}


class ConfigError(ValueError):
    """An invalid startup configuration; the message is one line naming parameter, value, rule."""


def rules_of(schema: Schema, name: str) -> list[Rule]:
    """The cross-field rules that involve ``name``."""
    return [r for r in schema.rules if name in r.params]


def rule_text(rule: Rule) -> str:
    """``beta2*q2 must lie in (1.5, 2)``."""
    what = rule.message or (rule.interval.describe() if rule.interval is not None else "")
    return f"{rule.label} {what}".strip()


def descriptor(schema: Schema, f: Field) -> ParameterDescriptor:
    """The ``ParameterDescriptor`` of one field.

    ROS ranges are closed: a finite interval with an open end gets its closed hull as the range;
    the open end (and any infinite one) is stated in ``additional_constraints`` and enforced by
    the on-set callback.
    """
    text = f.description + (f" [{f.unit}]" if f.unit else "")
    rules = rules_of(schema, f.name)
    if rules:
        text += "; rule: " + "; ".join(rule_text(r) for r in rules)
    d = ParameterDescriptor(
        name=f.name, type=ROS_TYPES[f.kind].value, description=text, read_only=f.read_only,
        dynamic_typing=False)
    iv = f.interval
    exact = False  # the ROS range states the interval exactly
    if iv is not None and iv.lo is not None and iv.hi is not None and math.isfinite(iv.lo) and math.isfinite(iv.hi):
        if f.kind == "double":
            d.floating_point_range = [FloatingPointRange(from_value=float(iv.lo), to_value=float(iv.hi), step=0.0)]
            exact = not (iv.lo_open or iv.hi_open)
        elif f.kind == "integer":
            lo = math.floor(iv.lo) + 1 if iv.lo_open and float(iv.lo).is_integer() else math.ceil(iv.lo)
            hi = math.ceil(iv.hi) - 1 if iv.hi_open and float(iv.hi).is_integer() else math.floor(iv.hi)
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
            exact = True
    extra = []
    if iv is not None and not exact:
        extra.append(("each element " if f.kind.endswith("_array") else "") + str(iv))
    if f.choices is not None:
        extra.append("one of " + ", ".join(map(str, f.choices)))
    if f.length is not None:
        extra.append(f"one per {f.length}" if isinstance(f.length, str) else f"{f.length} elements")
    d.additional_constraints = "; ".join(extra)
    return d


def to_ros(f: Field, value: Any) -> Any:
    """A schema value as an rclpy parameter value (coerced; tuples become lists)."""
    value = f.coerce(value)
    return list(value) if f.kind.endswith("_array") else value


def from_ros(f: Field, param: Parameter) -> Any:
    """An rclpy parameter value as a schema value ("not set" arrays read as ``()``)."""
    if param.type_ == Parameter.Type.NOT_SET:
        return () if f.kind.endswith("_array") else None
    return tuple(param.value) if f.kind.endswith("_array") else param.value


def _ros_type_name(value: Any) -> str:
    try:
        return Parameter.Type.from_parameter_value(value).name.lower()
    except TypeError:
        return type(value).__name__


class SchemaParameters:
    """Declares ``schema`` on ``node``, validates sets, keeps a typed snapshot.

    ``values`` is the validated snapshot (read-only mapping); ``version`` increments after every
    successful set. ``check(candidate)``, if given, runs on a candidate set that passed the
    schema and returns a reason to refuse it (node-specific checks: per-joint lengths, whether
    the core objects can be built); it is not called at startup, where the node builds them.
    """

    def __init__(
        self, node: Node, schema: Schema,
        check: Callable[[Mapping[str, Any]], str | None] | None = None,
    ) -> None:
        self._node = node
        self.schema = schema
        self._check = check
        raw = {f.name: self._declare(f) for f in schema}
        try:
            values = schema.validate(raw)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        self._values: Mapping[str, Any] = MappingProxyType(values)
        self.version = 0
        self._warn_unknown_overrides()
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._commit)

    @property
    def values(self) -> Mapping[str, Any]:
        return self._values

    def __getitem__(self, name: str) -> Any:
        return self._values[name]

    # -- declaration ------------------------------------------------------------------------
    def _declare(self, f: Field) -> Any:
        """Declare one field (override from the params file / command line, else the default)."""
        d = descriptor(self.schema, f)
        try:
            if f.kind.endswith("_array") and not len(f.default):
                param = self._node.declare_parameter(f.name, ROS_TYPES[f.kind], d)
            else:
                param = self._node.declare_parameter(f.name, to_ros(f, f.default), d)
        except (InvalidParameterTypeException, InvalidParameterValueException):
            raise ConfigError(self._override_error(f)) from None
        return from_ros(f, param)

    def _override_error(self, f: Field) -> str:
        """Why an override was refused, in the schema's words (re-read with dynamic typing)."""
        value = self._node.declare_parameter(f.name, None, ParameterDescriptor(dynamic_typing=True)).value
        err = self.schema.field_error(f.name, value)
        if err is None:
            hint = f" (write {float(value)!r})" if f.kind == "double" and isinstance(value, int) else ""
            err = f"{f.name} = {value!r} is of type {_ros_type_name(value)}, must be of type {f.kind}{hint}"
        return err

    def _warn_unknown_overrides(self) -> None:
        """One WARN for overrides (params file, ``-p``) that name no parameter of this node."""
        overrides = getattr(self._node, "_parameter_overrides", {})
        unknown = sorted(name for name in overrides if not self._node.has_parameter(name))
        if not unknown:
            return
        hints = []
        for name in unknown:
            close = difflib.get_close_matches(name, list(self.schema.fields), n=1)
            hints.append(f"{name} (did you mean {close[0]}?)" if close else name)
        self._node.get_logger().warn(f"ignoring unknown parameter(s): {', '.join(hints)}")

    # -- run-time sets ----------------------------------------------------------------------
    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        proposed: dict[str, Any] = {}
        for p in params:
            f = self.schema.fields.get(p.name)
            if f is None:
                continue  # not ours (use_sim_time, ...): rclpy's own checks apply
            value = from_ros(f, p)
            err = self.schema.field_error(p.name, value)
            if err is not None:
                return SetParametersResult(successful=False, reason=err)
            proposed[p.name] = f.coerce(value)
        if not proposed:
            return SetParametersResult(successful=True)
        merged = {**self._values, **proposed}
        errors = self.schema.cross_errors(merged)
        if errors:
            return SetParametersResult(successful=False, reason=errors[0] + self._hint(merged, proposed))
        reason = self._check(merged) if self._check is not None else None
        return SetParametersResult(successful=reason is None, reason=reason or "")

    def _hint(self, merged: Mapping[str, Any], proposed: Mapping[str, Any]) -> str:
        """Advice for a coupled rule broken by a set that leaves its other parameters alone."""
        for r in self.schema.rules:
            others = [n for n in r.params if n not in proposed]
            if set(r.params) & set(proposed) and others and r.check(merged) is not None:
                return (f" (coupled with {', '.join(others)}: set {', '.join(r.params)} together with "
                        f"set_parameters_atomically, or change {', '.join(others)} first)")
        return ""

    def _commit(self, params: list[Parameter]) -> None:
        changed = {p.name: self.schema.fields[p.name].coerce(from_ros(self.schema.fields[p.name], p))
                   for p in params if p.name in self.schema.fields}
        if not changed:
            return
        self._values = MappingProxyType({**self._values, **changed})
        self.version += 1


def exit_on_config_error(node_name: str, error: Exception | str) -> NoReturn:
    """Print ``<node>: invalid configuration: <reason>`` on stderr and exit with status 2."""
    print(f"{node_name}: invalid configuration: {str(error).splitlines()[0]}", file=sys.stderr)
    raise SystemExit(2)


# -- params files given on the command line ---------------------------------------------------
_PARAMS_SHAPE = "must map node names to {ros__parameters: {name: value}}"


def params_file_args(argv: Sequence[str]) -> list[str]:
    """The ``--params-file`` paths among the ``--ros-args`` of ``argv``."""
    files, ros = [], False
    it = iter(argv)
    for arg in it:
        if arg == "--ros-args":
            ros = True
        elif arg == "--":
            ros = False
        elif ros and arg == "--params-file":
            files.append(next(it, ""))
    return files


def _kind(value: Any) -> str:
    return {bool: "bool", int: "integer", float: "double", str: "string"}.get(type(value), type(value).__name__)


def _check_parameters(where: str, params: Mapping[Any, Any], prefix: str = "") -> str | None:
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            err = _check_parameters(where, value, f"{name}.")
            if err:
                return err
        elif value is None:
            return f"{where}: parameter {name} has no value"
        elif isinstance(value, list) and len({_kind(v) for v in value}) > 1:
            kinds = " and ".join(sorted({_kind(v) for v in value}))
            return (f"{where}: {name} = {value!r} mixes {kinds} elements: an array parameter has one type "
                    "(write 1.0, not 1, in a double array)")
    return None


def _check_sections(path: str, mapping: Mapping[Any, Any], keys: tuple[str, ...] = ()) -> str | None:
    for key, value in mapping.items():
        where = "/".join((*keys, str(key)))
        if key == "ros__parameters":
            if not isinstance(value, dict):
                return f"params file {path}: {where} = {value!r} must be a mapping of parameter names to values"
            err = _check_parameters(f"params file {path}: {'/'.join(keys)}", value)
        elif isinstance(value, dict) and value:
            err = _check_sections(path, value, (*keys, str(key)))
        else:
            return (f"params file {path}: {where} = {value!r} is not inside a ros__parameters mapping "
                    f"(the file {_PARAMS_SHAPE})")
        if err:
            return err
    return None


def check_params_file(path: str) -> str | None:
    """Why rcl would refuse (or silently ignore) the params file ``path``, in one line; None if fine.

    rcl parses ``--params-file`` itself, inside ``rclpy.init``: its errors are long, carry C source
    locations and come with an extra ERROR log line; a file that is a YAML scalar or a node section
    without ``ros__parameters`` it accepts and ignores. This check runs first, with PyYAML.
    """
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        return f"params file {path!r} cannot be read: {getattr(exc, 'strerror', None) or exc}"
    try:
        content = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        return f"params file {path}: invalid YAML{where}: {problem}"
    if not isinstance(content, dict) or not content:
        what = "is empty" if content in (None, {}) else f"holds a {_kind(content)} ({str(content)[:80]!r})"
        return f"params file {path} {what}: it {_PARAMS_SHAPE}"
    return _check_sections(path, content)


def _rcl_reason(exc: Exception) -> str:
    """rcl's init error on one line, without its C source locations."""
    return re.sub(r",? at /\S+:\d+", "", str(exc).splitlines()[0]).strip()


def _init(args: list[str] | None) -> None:
    """``rclpy.init`` with rcl's own "Failed to parse global arguments" ERROR line muted (the
    caller prints the reason); a ``--log-level rcl:=...`` of the user still applies."""
    set_logger_level("rcl", LoggingSeverity.FATAL)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    if get_logger_level("rcl") == LoggingSeverity.FATAL:
        set_logger_level("rcl", LoggingSeverity.UNSET)


# -- start-up and shutdown of a node process -------------------------------------------------
#: If set, a node process writes ``{topic: messages published}`` as JSON to this path at exit
#: and waits for a second signal before it leaves the graph (see :func:`run_node`).
PUBLISH_COUNTS_ENV = "PTSMC_PUBLISH_COUNTS"
#: Supervised shutdown: wall time the node keeps its participant after reporting, at most.
LINGER_MAX = 5.0


def count_publishes() -> dict[Publisher, int]:
    """From now on, count the messages published by every rclpy ``Publisher`` of this process.

    Patched on the class, so that a bound ``publish`` kept by a node (or a publisher created
    later) counts too; one dict update per message.
    """
    counts: dict[Publisher, int] = {}
    publish = Publisher.publish

    def counted(self: Publisher, msg: Any) -> None:
        publish(self, msg)
        counts[self] = counts.get(self, 0) + 1
    Publisher.publish = counted  # type: ignore[method-assign]
    return counts


def discovery_settings() -> str:
    """The DDS discovery environment of this process, as logged at start."""
    names = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", "ROS_DOMAIN_ID")
    return ", ".join(f"{name}={os.environ[name]}" for name in names if os.environ.get(name))


def _report_publishes(node: Node, counts: Mapping[Publisher, int]) -> None:
    by_topic: dict[str, int] = {}
    for pub in node.publishers:
        by_topic[pub.topic_name] = by_topic.get(pub.topic_name, 0) + counts.get(pub, 0)
    node.get_logger().info("published: " + ", ".join(f"{t}={n}" for t, n in sorted(by_topic.items())))
    path = os.environ.get(PUBLISH_COUNTS_ENV)
    if path:
        try:
            tmp = Path(f"{path}.{os.getpid()}.tmp")  # whole or absent for a reader polling for it
            tmp.write_text(json.dumps(dict(sorted(by_topic.items())), indent=1) + "\n")
            os.replace(tmp, path)
        except OSError as exc:
            print(f"{node.get_name()}: cannot write {path}: {exc.strerror}", file=sys.stderr)


#: ``single`` selects rclpy's SingleThreadedExecutor instead of the default EventsExecutor.
EXECUTOR_ENV = "PTSMC_EXECUTOR"


def make_executor(context: rclpy.Context | None = None):
    """The nodes' executor: rclpy's EventsExecutor (issue 6: ~35-40 % less CPU per lockstep cycle
    than the SingleThreadedExecutor, which rebuilds its wait set at every wake-up), driven by
    ``spin_once`` (its ``spin()`` never runs a Python callback in rclpy 7.1.6);
    ``$PTSMC_EXECUTOR=single`` falls back to the SingleThreadedExecutor."""
    if os.environ.get(EXECUTOR_ENV, "events") == "single":
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)


def run_node(node_name: str, make_node: Callable[[], Node], args: list[str] | None = None,
             fast_exit: bool = True) -> None:
    """Entry-point body: check the params files, init, build the node (one line on stderr and
    status 2 on a bad configuration), spin until SIGINT/SIGTERM, shut down in order (status 0).

    rclpy's own signal handler shuts the context down from inside the handler, which under load
    can race with a message being taken (segfaults or pybind11 errors at exit); here both signals
    only set a flag that the spin loop checks between callbacks (at least every 0.1 s). Shutdown:
    stop spinning, log ``published: <topic>=<count>, ...``, destroy the node, shut rclpy down and
    destroy the context (the DDS participant: peers see the node leave at once).

    Supervised (``$PTSMC_PUBLISH_COUNTS`` set, e.g. by ``ptsmc demo``): the counts also go to that
    file as JSON, and the node then keeps its DDS participant until a second SIGINT/SIGTERM (at most
    ``LINGER_MAX``): a sample still in flight to a recorder (shared-memory buffers belong to the
    writer's participant, reliable repairs need the writer) is not lost; the supervisor sends the
    second signal once its recorder has every message. A supervised node whose parent process died
    stops by itself. (Waiting for acknowledgements instead would take up to Fast DDS's heartbeat
    period, 3 s by default.)

    ``fast_exit``: then end the process (status 0, stdio flushed) without the interpreter's module
    teardown, which takes 0.3 s and more under load (numba/llvmlite, pinocchio) while nothing is
    left to clean up; so the process exits well within 2 s of the signal.
    """
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    for path in params_file_args(sys.argv if args is None else args):
        reason = check_params_file(path)
        if reason:
            exit_on_config_error(node_name, reason)
    try:
        _init(args)
    except rclpy_implementation.RCLError as exc:  # e.g. a malformed -p override
        exit_on_config_error(node_name, _rcl_reason(exc))
    counts = count_publishes()
    try:
        node = make_node()
    except ConfigError as exc:
        rclpy.try_shutdown()
        exit_on_config_error(node_name, exc)
    node.get_logger().info(f"discovery: {discovery_settings()}")
    supervised = bool(os.environ.get(PUBLISH_COUNTS_ENV))
    parent = os.getppid()
    if supervised:
        def orphaned() -> None:
            if os.getppid() != parent:
                stop.set()
        node.create_timer(1.0, orphaned, clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor = make_executor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    finally:
        executor.shutdown()
        stop.clear()  # before the report: a second signal from now on ends the linger
        _report_publishes(node, counts)
        if supervised and parent == os.getppid():
            stop.wait(LINGER_MAX)
        context = node.context
        node.destroy_node()
        rclpy.try_shutdown()
        del node, executor
        context.destroy()
    if fast_exit:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)


# -- params files ---------------------------------------------------------------------------
def params_section(schema: Schema, values: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``{name: value}`` for every field (``values`` over the defaults), validated, ROS-typed."""
    checked = schema.validate(dict(values or {}))
    return {f.name: to_ros(f, checked[f.name]) for f in schema}


def _yaml_value(value: Any) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=10_000).strip().removesuffix("\n...").strip()


def render_params_yaml(
    sections: Sequence[tuple[str, Schema, Mapping[str, Any]]], header: str = "",
) -> str:
    """A ROS 2 params file: one ``<node>: ros__parameters:`` section per (node, schema, values).

    Each parameter is preceded by a comment with its description, unit and constraints; empty
    arrays are written as comments only (the params-file parser reads ``[]`` as "not set").
    """
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    for node_name, schema, values in sections:
        section = params_section(schema, values)
        lines += [f"{node_name}:", "  ros__parameters:"]
        for f in schema:
            constraints = f.constraint_text()
            unit = f" [{f.unit}]" if f.unit else ""
            lines.append(f"    # {f.description}{unit}" + (f"; {constraints}" if constraints else ""))
            value = section[f.name]
            if isinstance(value, list) and not value:
                lines.append(f"    # {f.name}: []  (not set: the default)")
            else:
                lines.append(f"    {f.name}: {_yaml_value(value)}")
        lines.append("")
    return "\n".join(lines)


# -- robot-model parameters (the sim's true model, the controller's nominal model) ----------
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
