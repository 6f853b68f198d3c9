"""Benchmark 4: ROS lockstep at a 1 kHz control rate, against a ping-pong floor.

Candidate: ``sim_robot_node`` + ``ptsmc_controller`` on ``params/example4.yaml`` (Example 4,
Theorem 3, lockstep, dt_control 1e-3 s, 10 RK4 sub-steps of 1e-4 s), two processes; the sim
rate (sim seconds per wall second) is read from the controller's /diagnostics ("last stamp"
against the receipt time, a 1 Hz topic: the observer adds no load on the loop). Also reported:
the CPU time (user + system, /proc/PID/stat) each node process spends per control step over
the same window - less sensitive than the rate to other load on the machine.
Comparison, in the same run: the same JointState -> Float64MultiArray round trip between two
tiny rclpy processes with no computation (``_pingpong.py``, same topics and QoS) and the same
executor loop. Measured per executor loop (``_ros.py``): ``events`` = the nodes' own ``main``
(rclpy's EventsExecutor in a ``spin_once`` loop), ``single`` = a SingleThreadedExecutor in the
same loop (the same node classes), optionally ``spin`` = ``SingleThreadedExecutor.spin()``.

``--rounds R`` alternates floor and lockstep R times per executor (medians); ``--baseline DIR``
also measures, interleaved in the same run, the nodes with DIR's ``ptsmc_ros`` /
``sim_robot_node`` packages (a copy of an older tree): before/after of a change in one run.

    python benchmarks/bench_ros_lockstep.py [--seconds 6] [--round-trips 3000] [--rounds 1]
        [--executors single events] [--baseline DIR] [--code DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import emit, log, median, summary
from _ros import EXECUTORS, HERE, node_command, processes, ros_env, use_private_domain

DT = 1e-3  # the control period of params/example4.yaml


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


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (0.0 once it is gone)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rpartition(")")[2].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _diagnostics_watch(seconds: float, pids: tuple[int, ...] = (), startup_timeout: float = 60.0
                       ) -> list[tuple[float, float, tuple[float, ...]]]:
    """(wall receipt time, controller's last stamp, CPU seconds of ``pids``) from /diagnostics
    while the loop runs."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    use_private_domain()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    samples: list[tuple[float, float, tuple[float, ...]]] = []
    try:
        node = rclpy.create_node("bench_lockstep_observer", context=ctx)

        def on_diag(msg: DiagnosticArray) -> None:
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                stamp = values.get("last stamp [s]")
                if stamp not in (None, "None"):
                    samples.append((time.monotonic(), float(stamp), tuple(cpu_seconds(p) for p in pids)))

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


def lockstep(kind: str, seconds: float, log_dir: str | None = None, code: str | None = None) -> dict:
    cmds = [node_command("sim", kind, [], code), node_command("controller", kind, [], code)]
    with processes(cmds, log_dir) as procs:
        samples = _diagnostics_watch(seconds, tuple(p.pid for p in procs))
        alive = [p.poll() is None for p in procs]
    moving = [s for s in samples if s[1] > 0.0]
    if len(moving) < 2:
        raise RuntimeError(f"lockstep ({kind}): the loop did not run (diagnostics {samples}, alive {alive})")
    (w0, s0, c0), (w1, s1, c1) = moving[0], moving[-1]
    steps = round((s1 - s0) / DT)
    cpu = {name: (b - a) / steps * 1e6 for name, a, b in zip(("sim", "controller"), c0, c1)}
    return {"sim_s_per_wall_s": (s1 - s0) / (w1 - w0), "window_wall_s": w1 - w0, "sim_s": s1 - s0,
            "diagnostics": len(samples), "cpu_us_per_step": cpu}


def _rate(fn, cpu: list | None = None) -> float:
    try:
        res = fn()
    except RuntimeError as exc:
        log(f"  failed: {exc}")
        return float("nan")
    if cpu is not None:
        cpu.append(res["cpu_us_per_step"])
    return res["sim_s_per_wall_s"]


def measure(kind: str, seconds: float, round_trips: int, rounds: int, log_dir: str | None,
            baseline: str | None, code: str | None = None) -> dict:
    """Floor, lockstep (and the baseline tree's lockstep) of one executor loop, alternated."""
    cpu: dict[str, list[dict[str, float]]] = {"lockstep": [], "baseline": []}
    runs = {"floor": lambda: _rate(lambda: floor(kind, round_trips)),
            "lockstep": lambda: _rate(lambda: lockstep(kind, seconds, log_dir, code), cpu["lockstep"])}
    if baseline:
        runs["baseline"] = lambda: _rate(lambda: lockstep(kind, seconds, log_dir, baseline), cpu["baseline"])
    rates: dict[str, list[float]] = {name: [] for name in runs}
    names = list(runs)
    for r in range(rounds):
        for name in (names if r % 2 == 0 else names[::-1]):
            rates[name].append(runs[name]())
            extra = ""
            if name in cpu and cpu[name] and len(cpu[name]) == len(rates[name]):
                extra = ", CPU per step " + ", ".join(f"{k} {v:.0f} us" for k, v in cpu[name][-1].items())
            log(f"ros {name} ({kind}), round {r + 1}: {rates[name][-1]:.3f} sim s/wall s{extra}")
    res = {name: {"sim_s_per_wall_s": median(v), "all": v} for name, v in rates.items()}
    for name, values in cpu.items():
        if values:
            res[name]["cpu_us_per_step"] = {k: median([v[k] for v in values]) for k in values[0]}
    res["ratio_floor_over_lockstep"] = res["floor"]["sim_s_per_wall_s"] / res["lockstep"]["sim_s_per_wall_s"]
    if baseline:
        res["speedup_over_baseline"] = res["lockstep"]["sim_s_per_wall_s"] / res["baseline"]["sim_s_per_wall_s"]
    return res


def run(seconds: float = 6.0, round_trips: int = 3000, log_dir: str | None = None, rounds: int = 1,
        executors: tuple[str, ...] = ("events", "single"), baseline: str | None = None,
        code: str | None = None) -> dict:
    res: dict = {"name": "ros_lockstep", "rounds": rounds, "baseline": baseline, "code": code}
    for kind in executors:
        res[kind] = measure(kind, seconds, round_trips, rounds, log_dir, baseline, code)
    first, *others = executors
    m = res[first]

    def rate(m: dict, name: str) -> float:
        return m[name]["sim_s_per_wall_s"]

    def cpu(m: dict, name: str) -> str:
        c = m[name].get("cpu_us_per_step")
        return f" (CPU/step: sim {c['sim']:.0f} us, controller {c['controller']:.0f} us)" if c else ""

    extra = [f"CPU/step sim {m['lockstep']['cpu_us_per_step']['sim']:.0f} us, controller "
             f"{m['lockstep']['cpu_us_per_step']['controller']:.0f} us"] if "cpu_us_per_step" in m["lockstep"] else []
    extra += [f"{kind} {rate(res[kind], 'lockstep'):.3g} sim s/wall s, ratio "
              f"{res[kind]['ratio_floor_over_lockstep']:.3g} vs its floor {rate(res[kind], 'floor'):.3g}"
              f"{cpu(res[kind], 'lockstep')}" for kind in others]
    if baseline:
        extra += [f"baseline tree ({kind}) {rate(res[kind], 'baseline'):.3g} sim s/wall s{cpu(res[kind], 'baseline')}, "
                  f"speed-up {res[kind]['speedup_over_baseline']:.3g}" for kind in executors]
    res["line"] = summary(
        "ros_lockstep", rate(m, "lockstep"), "sim s/wall s", m["ratio_floor_over_lockstep"],
        f"ping-pong floor {rate(m, 'floor'):.3g} sim s/wall s (Example 4, 1 kHz, executor loop {first}; "
        "ratio = floor rate / lockstep rate" + (f"; medians of {rounds} rounds" if rounds > 1 else "") + ")",
        "; ".join(extra))
    return res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0, help="wall seconds of lockstep measured per executor")
    ap.add_argument("--round-trips", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=1, help="alternated floor/lockstep measurements per executor")
    ap.add_argument("--executors", nargs="+", choices=EXECUTORS, default=["events", "single"])
    ap.add_argument("--baseline", default=None, help="a tree whose ptsmc_ros / sim_robot_node to compare against")
    ap.add_argument("--code", default=None,
                    help="measure this tree's ptsmc_ros / sim_robot_node, not the working tree's")
    ap.add_argument("--log-dir", default=None, help="keep the nodes' output here")
    a = ap.parse_args(argv)
    emit(run(a.seconds, a.round_trips, a.log_dir, a.rounds, tuple(a.executors), a.baseline, a.code))


if __name__ == "__main__":
    main()
