"""``sim_robot``: the true robot model, integrated with the core's plant step, over ROS 2.

Publishes ``/clock``, ``/joint_states`` (stamped with sim time; ``effort`` = the torque applied
over the step that ended at this state) and ``~/disturbance`` (JointState ``effort`` = the
external torque at the state's time); applies ``/effort_controller/commands``
(Float64MultiArray, order = ``joints``). ``/clock`` and ``~/disturbance`` are published (one per
state, as ``/joint_states``) only while they have a subscriber (``get_subscription_count()``
checked at every state: a publication nobody has matched reaches nobody); ``~/disturbance`` and
``/diagnostics`` go without rclpy's default QoS-event handlers (:func:`ptsmc_ros.runtime.diagnostics.no_events`).

Modes:

- ``lockstep``: publish state k, wait for the next command message, step with it, publish
  state k+1. Stepping starts once a controller is matched (a publisher on the command topic and
  a subscriber on ``/joint_states``). With no command within ``command_timeout`` (wall time) the
  same state (same stamp) is published again; the controller computes once per stamp, so a
  repeat only reaches a controller that missed it. Results do not depend on CPU speed.
- ``realtime``: wall-clock pacing (``real_time_factor``), a fixed number of RK4 sub-steps per
  control period, the latest command held (zero effort once older than ``command_timeout``).

Run-time disturbances, like Gazebo's ApplyJointEffort: ``~/apply_joint_effort``
(trajectory_msgs/JointTrajectory): ``joint_names`` + per point ``effort`` (added torque);
``header.stamp`` = start on the sim clock (zero = now); point i acts from the previous point's
``time_from_start`` (0 for the first) to its own, both counted from the start (bounds a quarter
plant step early, so that no RK stage time ties with one). A single point with
``time_from_start`` = 0 acts until ``~/reset``; a message without points clears every run-time
effort. JointState has no duration field, hence this type.

``/diagnostics`` (1 Hz, ``sim_robot: plant``) also counts since start (not reset by ``~/reset``):
``steps`` (control periods integrated), ``states_published`` (re-sends included),
``states_resent`` (lockstep re-sends), ``commands_received`` (valid ones) and
``commands_unexpected`` (lockstep: a valid command with no state waiting for one, not applied).
In a lockstep run of N periods without faults: N steps, N + 1 states, one command per state.

Faults:

- Bad commands (wrong length, NaN/inf) are dropped and counted; the last valid command stays in
  effect (realtime: it is held, subject to ``command_timeout``; lockstep: the step keeps waiting
  for a valid command and the state is re-sent after ``command_timeout``). A WARN is logged at most
  once a second and ``/diagnostics`` (1 Hz, ``sim_robot: plant``) carries ``commands_dropped``
  and ``last_drop_reason`` (WARN level while drops keep happening).
- Controller death: realtime applies zero effort once the latest command is older than
  ``command_timeout`` (and keeps stepping and publishing; diagnostics WARN "command timeout");
  a restarted controller's commands are applied again as they arrive. Lockstep never steps
  without a command: it re-publishes the same state every ``command_timeout`` until a command
  arrives, so a restarted controller picks up at the state where the old one stopped.
- A diverging plant (:class:`PlantDiverged`: a non-finite state after the RK4 step) stops the
  stepping (and state publishing): one ERROR log line names the time, the last finite state is
  kept (it was the last one published), ``/diagnostics`` reports ERROR until ``~/reset``; a
  non-finite JointState is never published.

Services: ``~/reset`` (std_srvs/Trigger: back to q0, dq0, t = 0, run-time efforts cleared; in
lockstep the state at t = 0 goes out 0.1 s later, after any command still in flight),
``~/pause`` (std_srvs/SetBool; in lockstep a command that arrives while paused is applied on
resume).
"""
from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from ptsmc_core.disturbances import PiecewiseConstant
from ptsmc_core.scenario import SIM_NODE, SIM_SCHEMA, SimConfig
from ptsmc_core.sim.plant import PlantDiverged
from ptsmc_ros.runtime.diagnostics import ERROR, OK, WARN, DiagnosticsPublisher, Status, fmt_stamp, no_events
from ptsmc_ros.runtime.parameters import SchemaParameters
from ptsmc_ros.runtime.process import run_node

#: Reliable like every ROS driver (REP 2003); a deep history so that a recorder that falls
#: behind for a moment (rclpy stalls of ~0.1 s) loses nothing.
STATE_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
WATCHDOG_PERIOD = 0.01
RESET_QUIET = 0.1  # lockstep: wall time between ~/reset and the new first state
MAX_CATCH_UP = 10  # realtime: control periods integrated per timer tick at most
MAX_EFFORT_POINTS = 10_000  # points per ~/apply_joint_effort message
MAX_EFFORTS = 100  # run-time efforts (messages) active at once


class SimRobot(Node):
    """The plant: state, clamp and time grid from :class:`PlantStepper`, I/O over ROS."""

    def __init__(self) -> None:
        super().__init__(SIM_NODE)
        self.params = SchemaParameters(self, SIM_SCHEMA, check=lambda v: self.config.check(v),
                                       resolve=self._configure)
        v = self.params.values
        self.robot = self.config.plant
        self.n = self.robot.nv
        self.joint_names = list(self.robot.joint_names)
        self._runtime: list[PiecewiseConstant] = []  # ~/apply_joint_effort, one term per message
        self._base = self.config.disturbance()  # the parameter's
        self.stepper = self.config.stepper(self._base)
        self._applied = self.params.version
        self.lockstep = v["mode"] == "lockstep"
        self.paused = v["start_paused"]
        self._tau_applied = np.zeros(self.n)
        self._started = False  # lockstep: the first state went out
        self._restart_at = 0.0  # lockstep: not before this (monotonic) time
        self._waiting = False  # lockstep: a state is out, its command has not arrived
        self._pending: np.ndarray | None = None  # lockstep: command received, step not taken yet
        self._published_at = 0.0
        self._latest = (np.zeros(self.n), -math.inf)  # realtime: (command, wall receive time)
        self._finished_logged = False
        self._dropped = 0  # bad commands dropped since start
        self._dropped_reported = 0  # ... at the last diagnostics message
        self._drop_reason = ""
        #: since start (not reset by ~/reset): control periods integrated, states published (each
        #: lockstep re-send counted in both), valid commands received, and lockstep commands that
        #: arrived with no state waiting for one (a duplicate or late command: not applied)
        self._counts = {"steps": 0, "states_published": 0, "states_resent": 0, "commands_received": 0,
                        "commands_unexpected": 0}
        self._diverged: str | None = None  # PlantDiverged message; stepping stopped until ~/reset
        steady = Clock(clock_type=ClockType.STEADY_TIME)

        self._clock_pub = self.create_publisher(ClockMsg, "/clock", STATE_QOS)
        self._state_pub = self.create_publisher(JointState, "/joint_states", STATE_QOS)
        self._dist_pub = self.create_publisher(JointState, "~/disturbance", STATE_QOS, event_callbacks=no_events())
        # reused messages: publish() serializes at the call
        self._state_msg = JointState(name=self.joint_names)
        self._clock_msg = ClockMsg()
        self._dist_msg = JointState(name=self.joint_names)
        self._cmd_sub = self.create_subscription(
            Float64MultiArray, "/effort_controller/commands", self._on_command, COMMAND_QOS)
        self.create_subscription(JointTrajectory, "~/apply_joint_effort", self._on_apply_effort, COMMAND_QOS)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)
        DiagnosticsPublisher(self, "plant", self.robot.label, self._diagnostics)
        if self.lockstep:
            self.create_timer(WATCHDOG_PERIOD, self._watchdog, clock=steady)
        else:
            self._rebase()
            self._timer = self.create_timer(v["dt_control"] / v["real_time_factor"], self._tick, clock=steady)
        self.get_logger().info(
            f"{self.robot.label}: joints {self.joint_names}, {v['mode']}, dt_control = {v['dt_control']:g} s, "
            f"{self.config.n_sub} RK4 steps of {v['dt_plant']:g} s" + (", paused" if self.paused else ""))

    # -- parameters ---------------------------------------------------------------------------
    def _configure(self, values: Mapping[str, Any]) -> Mapping[str, Any]:
        """The start-up values -> the config (ConfigError if invalid); what empty arrays stand for."""
        self.config = SimConfig.from_values(values)
        return self.config.resolved()

    def _refresh(self) -> None:
        """Take the current parameter snapshot if it changed (at the start of a step)."""
        if self.params.version != self._applied:
            self._applied = self.params.version
            v = self.params.values
            self._base = self.config.disturbance(v)
            self._sync_disturbance()
            self.stepper.effort_limit = self.config.effort_limit(v)

    def _sync_disturbance(self) -> None:
        """The stepper integrates the parameter's disturbance itself while no run-time effort is
        active (the core then evaluates a sum of sines inside its compiled step), else the sum."""
        self.stepper.set_disturbance(self._disturbance if self._runtime else self._base)

    def _disturbance(self, t: float) -> np.ndarray:
        total = self._base(t)
        for term in self._runtime:
            total = total + term(t)
        return total

    # -- stepping -----------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        duration = self.params["duration"]
        return duration > 0.0 and self.stepper.t >= duration - 0.5 * self.stepper.dt

    def _step(self, tau: np.ndarray) -> bool:
        """One control period with ``tau``; False (and paused) if the plant diverged."""
        self._refresh()
        self._expire_efforts()
        applied, _ = self.stepper.clamp(tau)
        try:
            self.stepper.step(tau)
        except PlantDiverged as exc:
            self.paused = True
            self._diverged = str(exc)
            self.get_logger().error(f"{exc}; stepping stopped, holding the last finite state at t = "
                                    f"{self.stepper.t:g} s (call ~/reset)")
            return False
        self._tau_applied = applied
        self._counts["steps"] += 1
        if self.finished and not self._finished_logged:
            self._finished_logged = True
            self.get_logger().info(f"duration reached at t = {self.stepper.t:g} s: stepping stopped")
        return True

    def _publish_state(self) -> None:
        state = self.stepper.state
        q, dq, tau = state.q.tolist(), state.dq.tolist(), self._tau_applied.tolist()
        if not all(map(math.isfinite, q + dq + tau)):
            return  # never a non-finite JointState (the stepper keeps the last finite state)
        sec, nanosec = divmod(round(state.t * 1e9), 1_000_000_000)  # = Time(nanoseconds=...).to_msg()
        msg = self._state_msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.position, msg.velocity, msg.effort = q, dq, tau
        self._state_pub.publish(msg)  # first: the controller waits for it
        self._counts["states_published"] += 1
        if self._clock_pub.get_subscription_count():
            clock = self._clock_msg
            clock.clock.sec, clock.clock.nanosec = sec, nanosec
            self._clock_pub.publish(clock)
        if self._dist_pub.get_subscription_count():
            dist = self._dist_msg
            dist.header.stamp.sec, dist.header.stamp.nanosec = sec, nanosec
            dist.effort = np.asarray(self._disturbance(state.t), float).tolist()
            self._dist_pub.publish(dist)
        self._published_at = time.monotonic()

    # lockstep
    def _matched(self) -> bool:
        return self._cmd_sub.get_publisher_count() > 0 and self._state_pub.get_subscription_count() > 0

    def _watchdog(self) -> None:
        if self.paused or self._diverged:
            return
        if not self._started:
            if self._matched() and time.monotonic() >= self._restart_at:
                self._started = self._waiting = True
                self._publish_state()
            return
        self._advance()
        timeout = self.params["command_timeout"]
        if self._waiting and timeout > 0.0 and time.monotonic() - self._published_at > timeout:
            self.get_logger().warn(
                f"no command for the state at t = {self.stepper.t:g} s within {timeout:g} s: publishing it again",
                throttle_duration_sec=5.0)
            self._counts["states_resent"] += 1
            self._publish_state()

    def _advance(self) -> None:
        """Lockstep: step with the pending command and publish the next state."""
        if self._pending is None or self.paused or self.finished or self._diverged:
            return
        tau, self._pending = self._pending, None
        if self._step(tau):
            self._waiting = True
            self._publish_state()

    # realtime
    def _rebase(self) -> None:
        self._wall_ref = time.monotonic()
        self._t_ref = self.stepper.t
        self._rtf = self.params["real_time_factor"]

    def _held_command(self) -> np.ndarray:
        tau, received = self._latest
        timeout = self.params["command_timeout"]
        return tau if timeout == 0.0 or time.monotonic() - received <= timeout else np.zeros(self.n)

    def _tick(self) -> None:
        if self.paused or self.finished or self._diverged:
            return
        if self.params["real_time_factor"] != self._rtf:
            self._timer.timer_period_ns = round(self.stepper.dt / self.params["real_time_factor"] * 1e9)
            self._rebase()
        target = self._t_ref + (time.monotonic() - self._wall_ref) * self._rtf
        dt = self.stepper.dt
        for _ in range(MAX_CATCH_UP):
            if self.stepper.t + 0.5 * dt > target or self.finished:
                return
            if not self._step(self._held_command()):
                return
            self._publish_state()
        if self.stepper.t + 0.5 * dt <= target:
            self.get_logger().warn(
                f"cannot keep up with real_time_factor = {self._rtf:g}: skipping ahead", throttle_duration_sec=5.0)
            self._rebase()

    # -- callbacks ----------------------------------------------------------------------------
    def _on_command(self, msg: Float64MultiArray) -> None:
        tau = np.asarray(msg.data, dtype=float)
        if tau.shape != (self.n,):
            reason = f"wrong length: {tau.size} values, need {self.n} (order {self.joint_names})"
        elif not np.isfinite(tau).all():
            reason = f"non-finite values {tau.tolist()}"
        else:
            reason = ""
        if reason:
            self._dropped += 1
            self._drop_reason = reason
            self.get_logger().warn(
                f"dropped a command ({reason}); {self._dropped} dropped so far, the last valid command stays "
                "in effect", throttle_duration_sec=1.0)
            return
        if self._diverged:
            return
        self._counts["commands_received"] += 1
        if not self.lockstep:
            self._latest = (tau, time.monotonic())
        elif self._waiting:
            self._waiting = False
            self._pending = tau
            self._advance()
        else:
            self._counts["commands_unexpected"] += 1

    def _on_apply_effort(self, msg: JointTrajectory) -> None:
        if not msg.points:
            self._runtime.clear()
            self._sync_disturbance()
            self.get_logger().info("run-time efforts cleared")
            return
        if len(msg.points) > MAX_EFFORT_POINTS or len(self._runtime) >= MAX_EFFORTS:
            self.get_logger().warn(
                f"rejected ~/apply_joint_effort: {len(msg.points)} points (at most {MAX_EFFORT_POINTS} per message) "
                f"with {len(self._runtime)} run-time efforts active (at most {MAX_EFFORTS}; an empty message "
                "clears them)", throttle_duration_sec=1.0)
            return
        unknown = [name for name in msg.joint_names if name not in self.joint_names]
        ends = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
        bad = unknown or len(set(msg.joint_names)) != len(msg.joint_names) or any(
            len(p.effort) != len(msg.joint_names) or not np.all(np.isfinite(p.effort)) for p in msg.points)
        if not bad and len(ends) > 1:
            bad = not all(b > a for a, b in zip([0.0, *ends], ends))
        if bad:
            self.get_logger().warn(
                f"rejected ~/apply_joint_effort: joint_names must be distinct names from {self.joint_names}, each "
                "point one finite effort per name, time_from_start increasing", throttle_duration_sec=1.0)
            return
        stamp = Time.from_msg(msg.header.stamp).nanoseconds * 1e-9
        start = stamp if stamp > 0.0 else self.stepper.t
        if len(ends) == 1 and ends[0] == 0.0:
            ends = [math.inf]
        shift = 0.25 * self.stepper.dt / self.stepper.n_sub  # edges off the RK stage times: no round-off ties
        columns = [self.joint_names.index(name) for name in msg.joint_names]
        efforts = np.zeros((len(msg.points), self.n))
        efforts[:, columns] = [list(p.effort) for p in msg.points]
        self._runtime.append(PiecewiseConstant([start - shift] + [start + end - shift for end in ends], efforts))
        self._sync_disturbance()
        self.get_logger().info(f"run-time effort on {list(msg.joint_names)} from t = {start:g} s "
                               f"until t = {start + ends[-1]:g} s")

    def _expire_efforts(self) -> None:
        """Drop the run-time efforts that ended before the coming step."""
        t = self.stepper.t
        if self._runtime and min(term.t_end for term in self._runtime) <= t:
            self._runtime = [term for term in self._runtime if term.t_end > t]
            self._sync_disturbance()

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._refresh()
        self.stepper.reset(*self.config.initial_state())
        self._runtime.clear()
        self._sync_disturbance()
        self._tau_applied = np.zeros(self.n)
        self._pending = None
        self._finished_logged = False
        if self._diverged:  # the pause came from the divergence; its command must not be held
            self._diverged = None
            self.paused = False
            self._latest = (np.zeros(self.n), -math.inf)
        if self.lockstep:  # restart after a quiet time: a command in flight must not count for t = 0
            self._started = self._waiting = False
            self._restart_at = time.monotonic() + RESET_QUIET
        else:
            self._rebase()
            self._publish_state()
        response.success = True
        response.message = f"reset to t = 0, q = {self.stepper.state.q.tolist()}"
        return response

    def _diagnostics(self) -> Status:
        new_drops = self._dropped - self._dropped_reported
        self._dropped_reported = self._dropped
        _, received = self._latest
        timeout = self.params["command_timeout"]
        if self._diverged:
            level, message = ERROR, f"{self._diverged}: stepping stopped (~/reset)"
        elif new_drops:
            level, message = WARN, f"{new_drops} bad command(s) dropped in the last second: {self._drop_reason}"
        elif (not self.lockstep and not self.paused and not self.finished and timeout > 0.0
              and time.monotonic() - received > timeout):
            level, message = WARN, "command timeout: zero effort applied"
        else:
            level, message = OK, "paused" if self.paused else "running"
        return Status(level, message, {
            "t": fmt_stamp(self.stepper.t),
            "mode": "lockstep" if self.lockstep else "realtime",
            "commands_dropped": self._dropped,
            **self._counts,
            "last_drop_reason": self._drop_reason,
            "diverged": self._diverged or "",
        })

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.paused = bool(request.data)
        if not self.paused:
            if self.lockstep:
                self._advance()
            else:
                self._rebase()
        response.success = True
        response.message = f"{'paused' if self.paused else 'running'} at t = {self.stepper.t:g} s"
        return response


def main(args: list[str] | None = None) -> None:
    """Entry point of ``sim_robot_node``."""
    run_node(SIM_NODE, SimRobot, args)


if __name__ == "__main__":
    main()
