"""Benchmark 4: ROS lockstep at a 1 kHz control rate, against a ping-pong floor.

Candidate: ``sim_robot_node`` + ``ptsmc_controller`` on ``params/example4.yaml`` (Example 4,
Theorem 3, lockstep, dt_control 1e-3 s, 10 RK4 sub-steps of 1e-4 s), two processes; the sim
rate (sim seconds per wall second) is read from the controller's /diagnostics ("last stamp"
against the receipt time, a 1 Hz topic: the observer adds no load on the loop).
Comparison, in the same run: the same JointState -> Float64MultiArray round trip between two
tiny rclpy processes with no computation (``_pingpong.py``, same topics and QoS).
Both are measured with the SingleThreadedExecutor (the nodes' own ``main``) and with rclpy's
EventsExecutor (the same node classes, run by ``_ros.py``).

    python benchmarks/bench_ros_lockstep.py [--seconds 6] [--round-trips 3000]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import emit, log, summary
from _ros import HERE, node_command, processes, ros_env, use_private_domain

EXECUTORS = ("single", "events")


def floor(kind: str, round_trips: int, nv: int = 2) -> dict:
    """Round trips per wall second of the ping-pong pair (as sim s per wall s at 1 kHz)."""
    ctrl = [sys.executable, os.path.join(HERE, "_pingpong.py"), "ctrl", kind, str(nv)]
    sim = [sys.executable, os.path.join(HERE, "_pingpong.py"), "sim", kind, str(round_trips), str(nv)]
    with processes([ctrl]):
        out = subprocess.run(sim, env=ros_env(), capture_output=True, text=True, timeout=120,
                             stdin=subprocess.DEVNULL)
    for line in out.stdout.splitlines():
        if line.startswith("{"):
            return json.loads(line)
    raise RuntimeError(f"ping-pong floor ({kind}) gave no result: {out.stdout[-500:]} {out.stderr[-2000:]}")


def _diagnostics_watch(seconds: float, startup_timeout: float = 60.0) -> list[tuple[float, float]]:
    """(wall receipt time, controller's last stamp) from /diagnostics while the loop runs."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    use_private_domain()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    samples: list[tuple[float, float]] = []
    try:
        node = rclpy.create_node("bench_lockstep_observer", context=ctx)

        def on_diag(msg: DiagnosticArray) -> None:
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                stamp = values.get("last stamp [s]")
                if stamp not in (None, "None"):
                    samples.append((time.monotonic(), float(stamp)))

        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        t0 = time.monotonic()
        while time.monotonic() - t0 < startup_timeout + seconds:
            ex.spin_once(timeout_sec=0.1)
            moving = [s for s in samples if s[1] > 0.0]
            if len(moving) >= 2 and moving[-1][0] - moving[0][0] >= seconds:
                break
        ex.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    return samples


def lockstep(kind: str, seconds: float, log_dir: str | None = None) -> dict:
    cmds = [node_command("sim", kind, []), node_command("controller", kind, [])]
    with processes(cmds, log_dir) as procs:
        samples = _diagnostics_watch(seconds)
        alive = [p.poll() is None for p in procs]
    moving = [s for s in samples if s[1] > 0.0]
    if len(moving) < 2:
        raise RuntimeError(f"lockstep ({kind}): the loop did not run (diagnostics {samples}, alive {alive})")
    (w0, s0), (w1, s1) = moving[0], moving[-1]
    return {"sim_s_per_wall_s": (s1 - s0) / (w1 - w0), "window_wall_s": w1 - w0, "sim_s": s1 - s0,
            "diagnostics": len(samples)}


def run(seconds: float = 6.0, round_trips: int = 3000, log_dir: str | None = None) -> dict:
    res: dict = {"name": "ros_lockstep"}
    for kind in EXECUTORS:
        f = floor(kind, round_trips)
        log(f"ros floor ({kind}): {f['round_trips_per_s']:.0f} round trips/s = {f['sim_s_per_wall_s']:.3f} sim s/wall s")
        try:
            ls = lockstep(kind, seconds, log_dir)
        except RuntimeError as exc:
            log(f"ros lockstep ({kind}): {exc}")
            ls = {"sim_s_per_wall_s": float("nan"), "error": str(exc)}
        log(f"ros lockstep ({kind}): {ls['sim_s_per_wall_s']:.3f} sim s/wall s")
        ls["ratio_floor_over_lockstep"] = f["sim_s_per_wall_s"] / ls["sim_s_per_wall_s"]
        res[kind] = {"floor": f, "lockstep": ls}
    s, e = res["single"], res["events"]
    res["line"] = summary(
        "ros_lockstep", s["lockstep"]["sim_s_per_wall_s"], "sim s/wall s",
        s["lockstep"]["ratio_floor_over_lockstep"],
        f"ping-pong floor {s['floor']['sim_s_per_wall_s']:.3g} sim s/wall s (Example 4, 1 kHz, SingleThreadedExecutor; "
        "ratio = floor rate / lockstep rate)",
        f"EventsExecutor {e['lockstep']['sim_s_per_wall_s']:.3g} sim s/wall s, ratio "
        f"{e['lockstep']['ratio_floor_over_lockstep']:.3g} vs its floor {e['floor']['sim_s_per_wall_s']:.3g}",
    )
    return res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0, help="wall seconds of lockstep measured per executor")
    ap.add_argument("--round-trips", type=int, default=3000)
    ap.add_argument("--log-dir", default=None, help="keep the nodes' output here")
    a = ap.parse_args(argv)
    emit(run(a.seconds, a.round_trips, a.log_dir))


if __name__ == "__main__":
    main()
