"""Benchmark 5: ROS realtime mode at 1 kHz - command latency and late cycles.

``sim_robot_node`` (``mode:=realtime``, real_time_factor 1, dt_control 1e-3 s) and
``ptsmc_controller`` on ``params/example4.yaml``; an observer in this process records the
receipt times of ``/joint_states`` and of the controller's ``~/command`` monitor (published
right after ``/effort_controller/commands``, stamped with the state's stamp, so each command is
paired with its state exactly).

* latency = the command's reception time - the state's publication time, both from the
  middleware's MessageInfo (``received_timestamp`` of the ``~/command`` monitor at the
  observer, ``source_timestamp`` of the state; one system clock), so the observer's own
  processing delays do not count;
* a cycle is late when its command was received after the next state was published (the sim
  stepped on with the previous command), or never (the controller skipped the state).

The comparison (ratio) is p99 against the 1 ms control period.

``--code DIR`` runs the nodes with DIR's ``ptsmc_ros`` / ``sim_robot_node`` packages (a copy of an
older tree, see ``_ros.py``) instead of the working tree's.

    python benchmarks/bench_ros_realtime.py [--seconds 8] [--warmup 2] [--code DIR]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import emit, log, quantile, summary
from _ros import node_command, processes, use_private_domain

DT = 1e-3


def observe(seconds: float, warmup: float, startup_timeout: float = 60.0):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    use_private_domain()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    states: dict[int, float] = {}
    commands: dict[int, float] = {}
    rates: list[float] = []
    try:
        node = rclpy.create_node("bench_realtime_observer", context=ctx)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

        def stamp_ns(msg) -> int:
            return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

        def on_state(msg, info) -> None:  # publication time of the state
            states.setdefault(stamp_ns(msg), info["source_timestamp"] * 1e-9)

        def on_command(msg, info) -> None:  # reception time of the command monitor
            commands.setdefault(stamp_ns(msg), info["received_timestamp"] * 1e-9)

        node.create_subscription(JointState, "/joint_states", on_state, qos)
        node.create_subscription(JointState, "/ptsmc_controller/command", on_command, qos)
        from diagnostic_msgs.msg import DiagnosticArray

        def on_diag(msg) -> None:
            for status in msg.status:
                for kv in status.values:
                    if kv.key == "update rate [1/s wall]" and commands:
                        rates.append(float(kv.value))

        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        t0 = time.monotonic()
        first = None
        while time.monotonic() - t0 < startup_timeout + warmup + seconds:
            ex.spin_once(timeout_sec=0.05)
            if first is None and commands:
                first = time.monotonic()
            if first is not None and time.monotonic() - first >= warmup + seconds:
                break
        ex.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    return states, commands, rates


def analyse(states: dict[int, float], commands: dict[int, float], warmup: float) -> dict:
    if not commands:
        raise RuntimeError(f"no command observed ({len(states)} states)")
    t_first = min(commands)  # stamps (ns) from the first answered state on
    start = t_first + round(warmup * 1e9)
    stamps = sorted(s for s in states if s >= start)
    if len(stamps) < 10:
        raise RuntimeError(f"too few states after the warm-up ({len(stamps)})")
    lat, late, missing = [], 0, 0
    for s, s_next in zip(stamps[:-1], stamps[1:]):
        rx = commands.get(s)
        if rx is None:
            missing += 1
            late += 1
            continue
        lat.append(rx - states[s])
        if rx > states[s_next]:
            late += 1
    n = len(stamps) - 1
    return {"cycles": n, "p50_ms": quantile(lat, 0.5) * 1e3, "p99_ms": quantile(lat, 0.99) * 1e3,
            "max_ms": max(lat) * 1e3 if lat else float("nan"), "late_share": late / n, "missing": missing,
            "states_per_wall_s": n / (states[stamps[-2]] - states[stamps[0]]) if n > 1 else float("nan")}


def run(seconds: float = 8.0, warmup: float = 2.0, log_dir: str | None = None, code: str | None = None) -> dict:
    extra = ["-p", "mode:=realtime", "-p", "real_time_factor:=1.0"]
    cmds = [node_command("sim", "single", extra, code), node_command("controller", "single", [], code)]
    with processes(cmds, log_dir):
        states, commands, rates = observe(seconds, warmup)
    res = analyse(states, commands, warmup)
    res["controller_updates_per_wall_s"] = rates
    log(f"ros realtime: {res}")
    res["name"] = "ros_realtime"
    res["line"] = summary(
        "ros_realtime", res["p50_ms"], "ms p50 latency", res["p99_ms"] / (DT * 1e3),
        f"the 1 ms control period (p99 {res['p99_ms']:.3g} ms; ratio = p99 / period)",
        f"late cycles {100 * res['late_share']:.2f} % of {res['cycles']} (missing {res['missing']})",
    )
    return res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--warmup", type=float, default=2.0)
    ap.add_argument("--log-dir", default=None)
    ap.add_argument("--code", default=None, help="a tree whose ptsmc_ros / sim_robot_node to run")
    a = ap.parse_args(argv)
    emit(run(a.seconds, a.warmup, a.log_dir, a.code))


if __name__ == "__main__":
    main()
