"""``ptsmc_controller``: the paper's robot controllers (and the baselines) as a ROS 2 node.

On every new ``/joint_states`` message (mapped by joint name; extra joints ignored) the
controller computes the torque for the message's stamp and publishes
``/effort_controller/commands`` (Float64MultiArray, order = ``joints``). A message with a
missing or duplicate joint name, position/velocity/effort arrays not one per name (an empty
velocity included) or a non-finite controlled value is rejected: no command, counted
(``rejected`` and ``last reject reason`` on /diagnostics), warned about at most once a second.
Stamps drive the time: a repeated stamp is ignored (``repeated_stamps``; the simulator re-sends
a state whose command it did not get); an earlier stamp (simulator reset) or one more than
``max_time_jump`` later is a time jump (``time_jumps``, ``last time jump``): ``on_time_jump`` =
reset resets the controller, keep keeps its estimates; a step backwards also restarts the
reference. Every command goes through one path: non-finite -> zero effort, then the clamp to
``effort_limit``; a non-finite torque also resets the controller (its estimates may be
non-finite too).

Subscription QoS: reliable, depth 10, not REP 2003's best-effort depth 1. In lockstep every
state must produce exactly one command: a best-effort drop would stall the loop until the
simulator re-sends. The simulator publishes one state at a time, so the queue stays short.

Monitoring (sensor_msgs/JointState, stamped with the state's stamp, named by ``joints``):
``~/reference`` position/velocity/effort = q_d, dq_d, ddq_d; ``~/error`` position/velocity =
e1 = q - q_d, e2 = dq - dq_d; ``~/sliding_surface`` position/velocity = s, s_a;
``~/adaptive_gain`` position/velocity/effort = b0_hat, b1_hat, b2_hat (the fixed b0, b1, b2
for the non-adaptive law); ``~/switching_gain`` position = k (k_hat); ``~/command`` effort = tau
after the effort clamp. Fields a controller does not have stay empty. ``/diagnostics`` at 1 Hz
(counters since start: ``updates`` = states computed, ``commands`` = messages on the command
topic, stale commands included, ``repeated_stamps``, ``rejected``, ...).
A monitor is built and published only while it has a subscriber (``get_subscription_count()``
checked at every update: a publication nobody has matched reaches nobody, so an echo, a
recorder or a test sees every message from its match on, as before). The monitor and
/diagnostics publishers go without rclpy's default QoS-event handlers (see
:func:`ptsmc_ros.runtime.diagnostics.no_events`);
the command topic and the subscriptions keep them.

Reference: from parameters (``reference`` = paper_exponential | sine | hold) or from
``~/joint_trajectory`` (trajectory_msgs/JointTrajectory): every controlled joint named once
(other names rejected), strictly increasing ``time_from_start``, reordered by name, interpolated
by :class:`SampledReference` (positions only: clamped cubic spline; with velocities: cubic
Hermite; with accelerations: quintic), starting at ``header.stamp`` (zero = the latest state's
time); a first point after the start is joined from the measured state. A trajectory without
points, a change of a reference parameter or a simulator reset returns to the parameter
reference.

No new valid state for ``state_timeout`` (wall time) after the first one: the ``stale_output``
command (zero effort, ros2_controllers' timeout convention; hold = the last command; gravity =
nominal G0 at the last position), re-sent every ``stale_period`` (0 = once) by a wall timer,
and an ERROR on /diagnostics until valid states resume (control then resumes by itself).
Service ``~/reset_adaptation`` (std_srvs/Trigger) resets the adaptive estimates (and any
integral state of the baselines).
"""
from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from ptsmc_core.references import HoldReference, Reference, SampledReference
from ptsmc_core.robot_control.base import RefSample
from ptsmc_core.robot_control.factory import apply_values, controller_kind
from ptsmc_core.scenario import CONTROLLER_NODE, CONTROLLER_NODE_SCHEMA, REFERENCE_PARAMS, ControllerConfig
from ptsmc_ros.runtime.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher, Status, fmt_stamp, no_events
from ptsmc_ros.runtime.parameters import SchemaParameters
from ptsmc_ros.runtime.process import run_node

STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: Monitoring and command topics: reliable with a deep history (recorders lose nothing).
OUTPUT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
MONITORS = ("reference", "error", "sliding_surface", "adaptive_gain", "switching_gain", "command")


def _seconds(duration: Any) -> float:
    return duration.sec + duration.nanosec * 1e-9


class PTSMCControllerNode(Node):
    """Parameters → core controller and reference; joint states → ``controller.update``."""

    def __init__(self) -> None:
        super().__init__(CONTROLLER_NODE)
        self.params = SchemaParameters(self, CONTROLLER_NODE_SCHEMA, check=lambda v: self.config.check(v),
                                       resolve=self._configure)
        v = self.params.values
        self.nominal = self.config.nominal
        self.joints = list(self.nominal.joint_names)
        self.n = self.nominal.nv
        self.controller = self.config.controller()
        self._applied = self.params.version
        self._ref_values = {k: v[k] for k in REFERENCE_PARAMS}
        self._param_ref: Reference | None = None  # built at the first state (hold needs q)
        self._trajectory: Reference | None = None
        self._index: dict[tuple[str, ...], list[int] | None] = {}
        self._t_last: float | None = None
        self._q_last: np.ndarray | None = None
        self._dq_last = np.zeros(self.n)
        self._rx_last = 0.0
        self._stale = False
        self._stale_sent = 0.0  # wall time of the last stale_output command
        self._tau_last = np.zeros(self.n)  # the last command published (for stale_output = hold)
        self._reject_reason = ""
        self._jump_last = ""
        self._stats = {"updates": 0, "commands": 0, "repeated_stamps": 0, "rejected": 0, "saturated": 0,
                       "clamped": 0, "nonfinite": 0, "time_jumps": 0, "stale_commands": 0}
        self._rate_mark = (time.monotonic(), 0)
        self._rate = 0.0

        self._cmd_pub = self.create_publisher(Float64MultiArray, "/effort_controller/commands", OUTPUT_QOS)
        self._cmd_msg = Float64MultiArray()  # reused: publish() serializes at the call
        self._monitors = {name: self.create_publisher(JointState, f"~/{name}", OUTPUT_QOS, event_callbacks=no_events())
                          for name in MONITORS}
        self._monitor_msgs = {name: JointState(name=self.joints) for name in MONITORS}
        self.create_subscription(JointState, "/joint_states", self._on_state, STATE_QOS)
        self.create_subscription(JointTrajectory, "~/joint_trajectory", self._on_trajectory, STATE_QOS)
        self.create_service(Trigger, "~/reset_adaptation", self._on_reset_adaptation)
        DiagnosticsPublisher(self, "control loop", self.nominal.name, self._diagnostics)
        self.create_timer(0.05, self._check_stale, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"{self.controller.label} on {self.nominal.label}: joints {self.joints}, reference {v['reference']}")

    # -- parameters ---------------------------------------------------------------------------
    def _configure(self, values: Mapping[str, Any]) -> Mapping[str, Any]:
        """The start-up values -> the config (ConfigError if invalid); what empty arrays stand for."""
        self.config = ControllerConfig.from_values(values)
        return self.config.resolved()

    def _refresh(self, q: np.ndarray) -> None:
        """Apply the parameter snapshot if it changed (at the start of an update)."""
        if self.params.version == self._applied:
            if self._param_ref is None:
                self._param_ref = self.config.reference(q, self.params.values)
            return
        self._applied = self.params.version
        v = self.params.values
        if controller_kind(self.controller.name) != v["controller"]:
            self.controller = self.config.controller(v)
            self.get_logger().info(f"switched to {self.controller.label}")
        else:
            apply_values(self.controller, v)
        ref_values = {k: v[k] for k in REFERENCE_PARAMS}
        if ref_values != self._ref_values or self._param_ref is None:
            self._ref_values = ref_values
            self._param_ref = self.config.reference(q, v)
            self._trajectory = None

    # -- the update ---------------------------------------------------------------------------
    def _indices(self, names: Sequence[str]) -> list[int] | str:
        """Where each controlled joint is in ``names``, or why the names are unusable."""
        key = tuple(names)
        if key not in self._index:
            where = {name: i for i, name in enumerate(key)}
            missing = [j for j in self.joints if j not in where]
            duplicate = sorted({name for name in key if key.count(name) > 1})
            if duplicate:
                self._index[key] = f"duplicate joint names {duplicate}"
            elif missing:
                self._index[key] = f"missing joints {missing} (names {list(key)})"
            else:
                self._index[key] = [where[j] for j in self.joints]
        return self._index[key]

    def _reject(self, why: str) -> None:
        self._stats["rejected"] += 1
        self._reject_reason = why
        self.get_logger().warn(f"rejected a joint state: {why}", throttle_duration_sec=1.0)

    def _on_state(self, msg: JointState) -> None:
        idx = self._indices(msg.name)
        if isinstance(idx, str):
            return self._reject(idx)
        n_names = len(msg.name)
        if len(msg.position) != n_names:
            return self._reject(f"{len(msg.position)} positions for {n_names} names")
        if len(msg.velocity) != n_names:
            return self._reject("empty velocity" if not len(msg.velocity)
                                else f"{len(msg.velocity)} velocities for {n_names} names")
        if len(msg.effort) not in (0, n_names):
            return self._reject(f"{len(msg.effort)} efforts for {n_names} names")
        stamp = msg.header.stamp
        t = (stamp.sec * 1_000_000_000 + stamp.nanosec) * 1e-9  # = Time.from_msg(stamp).nanoseconds * 1e-9
        if t == self._t_last:
            self._stats["repeated_stamps"] += 1
            return
        q = np.array([msg.position[i] for i in idx], dtype=float)
        dq = np.array([msg.velocity[i] for i in idx], dtype=float)
        if not (np.isfinite(q).all() and np.isfinite(dq).all()):
            return self._reject("non-finite position or velocity")
        if self._t_last is not None and (t < self._t_last or t - self._t_last > self.params["max_time_jump"]):
            self._on_time_jump(self._t_last, t)
        self._t_last, self._q_last, self._dq_last = t, q, dq
        self._rx_last = time.monotonic()
        self._stale = False
        self._refresh(q)
        ref = (self._trajectory if self._trajectory is not None else self._param_ref)(t)
        try:
            with np.errstate(all="ignore"):
                tau = np.asarray(self.controller.update(t, q, dq, ref), dtype=float).reshape(self.n)
        except (ArithmeticError, ValueError) as exc:  # an extreme state must not kill the node
            self.get_logger().error(f"controller failed at t = {t:g} s ({exc}): sending zero effort",
                                    throttle_duration_sec=1.0)
            tau = np.full(self.n, np.nan)
        if not np.isfinite(tau).all():  # its states may be poisoned: start afresh at the next state
            self.controller.reset()
        tau = self._publish_command(tau, f"t = {t:g} s")
        self._publish_monitors(stamp, ref, tau)

    def _publish_command(self, tau: np.ndarray, where: str) -> np.ndarray:
        """The single path to the command topic: non-finite -> zero effort, then the effort clamp."""
        if not np.isfinite(tau).all():
            self._stats["nonfinite"] += 1
            self.get_logger().error(f"non-finite torque at {where}: sending zero effort", throttle_duration_sec=1.0)
            tau = np.zeros(self.n)
        limit = self.controller.effort_limit
        tau = np.minimum(np.maximum(tau, -limit), limit)  # = np.clip for finite tau, faster
        self._tau_last = tau
        self._cmd_msg.data = tau.tolist()
        self._cmd_pub.publish(self._cmd_msg)
        self._stats["commands"] += 1
        return tau

    def _on_time_jump(self, t_prev: float, t: float) -> None:
        """A step backwards (simulator reset) or forward by more than ``max_time_jump``."""
        self._stats["time_jumps"] += 1
        kind = "back" if t < t_prev else "forward"
        policy = self.params["on_time_jump"]
        self._jump_last = f"{kind}: {t_prev:g} -> {t:g} s ({policy})"
        if policy == "reset":
            self.controller.reset()
        if kind == "back":  # the reference restarts with the simulation
            self._trajectory = None
            self._param_ref = None
        done = "controller reset" if policy == "reset" else "estimates kept"
        self.get_logger().warn(f"time jumped {kind} ({t_prev:g} -> {t:g} s): {done}", throttle_duration_sec=1.0)

    def _publish_monitors(self, stamp: Any, ref: RefSample, tau: np.ndarray) -> None:
        out = self.controller.last
        self._stats["updates"] += 1
        self._stats["saturated"] += bool(out is not None and out.saturated)
        self._stats["clamped"] += bool(out is not None and out.effort_clamped)
        live = [name for name, pub in self._monitors.items() if pub.get_subscription_count()]
        if not live:
            return
        sig = out.signals if out is not None else {}
        if "b0_hat" in sig:
            gains = (sig["b0_hat"], sig["b1_hat"], sig["b2_hat"])
        elif controller_kind(self.controller.name) == "ptsmc":
            gains = (self.controller.b0, self.controller.b1, self.controller.b2)
        else:
            gains = ((), (), ())
        fields = {
            "reference": (ref.q, ref.dq, ref.ddq),
            "error": (out.e, out.de, ()) if out is not None else ((), (), ()),
            "sliding_surface": (sig.get("s", ()), sig.get("s_a", ()), ()),
            "adaptive_gain": gains,
            "switching_gain": (sig.get("k", ()), (), ()),
            "command": ((), (), tau),
        }
        for name in live:
            position, velocity, effort = fields[name]
            msg = self._monitor_msgs[name]  # reused: publish() serializes at the call
            msg.header.stamp = stamp
            msg.position = np.asarray(position, float).tolist()
            msg.velocity = np.asarray(velocity, float).tolist()
            msg.effort = np.asarray(effort, float).tolist()
            self._monitors[name].publish(msg)

    # -- reference from a trajectory ----------------------------------------------------------
    def _on_trajectory(self, msg: JointTrajectory) -> None:
        if not msg.points:
            self._trajectory = None
            self.get_logger().info("empty trajectory: back to the parameter reference")
            return
        try:
            self._trajectory = self._sampled(msg)
        except ValueError as exc:
            self.get_logger().warn(f"rejected ~/joint_trajectory: {exc}")
            return
        self.get_logger().info(f"following a trajectory of {len(msg.points)} points")

    def _sampled(self, msg: JointTrajectory) -> Reference:
        names = list(msg.joint_names)
        unknown = [name for name in names if name not in self.joints]
        if unknown or len(set(names)) != len(names) or set(names) != set(self.joints):
            raise ValueError(f"joint_names {names} must name each of {self.joints} once")
        order = [names.index(j) for j in self.joints]
        times = np.array([_seconds(p.time_from_start) for p in msg.points])
        if np.any(np.diff(times) <= 0.0) or times[0] < 0.0:
            raise ValueError(f"time_from_start {times.tolist()} must be >= 0 and strictly increasing")

        def column(field: str) -> np.ndarray | None:
            rows = [getattr(p, field) for p in msg.points]
            if not all(len(r) == len(names) for r in rows):
                if field == "positions" or any(len(r) for r in rows):
                    raise ValueError(f"every point needs {len(names)} {field} (or none, except positions)")
                return None
            a = np.asarray(rows, dtype=float)[:, order]
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{field} must be finite")
            return a

        q, dq, ddq = column("positions"), column("velocities"), column("accelerations")
        if dq is None:
            ddq = None
        stamp = Time.from_msg(msg.header.stamp).nanoseconds * 1e-9
        start = stamp if stamp > 0.0 else (self._t_last or 0.0)
        t = start + times
        if times[0] > 0.0:  # join from the measured state
            q_now = self._q_last if self._q_last is not None else q[0]
            t = np.concatenate(([start], t))
            q = np.vstack((q_now, q))
            dq = None if dq is None else np.vstack((self._dq_last, dq))
            ddq = None if ddq is None else np.vstack((np.zeros(self.n), ddq))
        if t.size == 1:
            return HoldReference(q[0])
        return SampledReference(t, q, dq, ddq)

    # -- services, health ---------------------------------------------------------------------
    def _on_reset_adaptation(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.controller.reset()
        adaptive = controller_kind(self.controller.name) == "adaptive"
        response.success = True
        response.message = ("adaptive estimates reset to b*_hat_init" if adaptive
                            else f"{self.controller.name} has no adaptation: its states were reset")
        return response

    def _stale_command(self) -> np.ndarray:
        kind = self.params["stale_output"]
        if kind == "hold":
            return self._tau_last.copy()
        if kind == "gravity" and self._q_last is not None:
            try:
                with np.errstate(all="ignore"):
                    return np.asarray(self.nominal.gravity(self._q_last), dtype=float).reshape(self.n)
            except (ArithmeticError, ValueError):
                return np.zeros(self.n)
        return np.zeros(self.n)

    def _check_stale(self) -> None:
        timeout = self.params["state_timeout"]
        if self._t_last is None or timeout <= 0.0:
            return
        now = time.monotonic()
        if not self._stale:
            if now - self._rx_last <= timeout:
                return
            self._stale = True
            self.get_logger().warn(f"no valid joint state for {timeout:g} s: sending "
                                   f"{self.params['stale_output']} output")
        else:
            period = self.params["stale_period"]
            if period <= 0.0 or now - self._stale_sent < period:
                return
        self._stale_sent = now
        self._stats["stale_commands"] += 1
        self._publish_command(self._stale_command(), "stale output")

    def _diagnostics(self) -> Status:
        now = time.monotonic()
        mark_t, mark_n = self._rate_mark
        self._rate = (self._stats["updates"] - mark_n) / max(now - mark_t, 1e-9)
        self._rate_mark = (now, self._stats["updates"])
        if self._t_last is None:
            level, message = WARN, "no joint state received yet"
        elif self._stale:
            age = now - self._rx_last
            level, message = ERROR, f"joint state stale ({age:.1f} s): {self.params['stale_output']} output sent"
        elif self.controller.last is not None and self.controller.last.saturated:
            level, message = WARN, "saturation active (effort clamp or numerical cap)"
        else:
            level, message = OK, "running"
        return Status(level, message, {
            "controller": self.controller.label,
            "reference": "~/joint_trajectory" if self._trajectory is not None else self.params["reference"],
            "last stamp [s]": fmt_stamp(self._t_last),
            "update rate [1/s wall]": f"{self._rate:.1f}",
            **self._stats,
            "last reject reason": self._reject_reason,
            "last time jump": self._jump_last,
        })


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ptsmc_controller``."""
    run_node(CONTROLLER_NODE, PTSMCControllerNode, args)


if __name__ == "__main__":
    main()
