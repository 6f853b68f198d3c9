"""Benchmark 6: ``ptsmc`` CLI latency with a warm graph daemon against no daemon.

``sim_robot_node`` and ``ptsmc_controller`` (``params/example4.yaml``) run in a private domain;
each round times, as a user's shell sees it (process start to exit), ``ptsmc node list``,
``ptsmc topic list`` and ``ptsmc topic echo /no_such_topic`` once with ``--no-daemon`` (cold:
the call discovers the graph itself) and once through a warm daemon (a private
``PTSMC_DAEMON_DIR``, stopped at the end), alternating the order. The summary is the warm
``node list`` median; the ratio is warm / cold.

    python benchmarks/bench_cli.py [--rounds 5]
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import emit, interleaved, log, median, summary
from _ros import BIN, PARAMS, processes, ros_env

PTSMC = os.path.join(BIN, "ptsmc")
#: name -> (argv, a line the output must contain)
CALLS = {"node_list": (["node", "list"], "/ptsmc_controller"), "topic_list": (["topic", "list"], "/joint_states"),
         "echo_unknown": (["topic", "echo", "/no_such_topic"], None)}


def _timed(argv: list[str], env: dict[str, str], expect: str | None = None) -> float:
    t0 = time.perf_counter()
    done = subprocess.run([PTSMC, *argv], env=env, capture_output=True, text=True, timeout=60)
    elapsed = time.perf_counter() - t0
    if expect is not None and expect not in done.stdout:
        raise RuntimeError(f"ptsmc {' '.join(argv)}: {expect!r} not in {done.stdout!r} ({done.stderr!r})")
    return elapsed


def run(rounds: int = 5) -> dict:
    home = tempfile.mkdtemp(prefix="ptsmcd-bench-")
    env = {**ros_env(), "PTSMC_DAEMON_DIR": home}
    nodes = [[os.path.join(BIN, exe), "--ros-args", "--params-file", PARAMS]
             for exe in ("sim_robot_node", "ptsmc_controller")]
    try:
        with processes(nodes):
            deadline = time.monotonic() + 60
            while "/ptsmc_controller" not in subprocess.run(
                    [PTSMC, "node", "list", "--no-daemon"], env=env, capture_output=True, text=True).stdout:
                if time.monotonic() > deadline:
                    raise RuntimeError("the nodes did not appear")
            subprocess.run([PTSMC, "daemon", "start"], env=env, check=True, capture_output=True)
            _timed(["node", "list"], env, "/ptsmc_controller")  # waits for the daemon's warm-up
            fns = {}
            for name, (argv, expect) in CALLS.items():
                fns[f"{name}_cold"] = lambda a=argv, e=expect: _timed([*a, "--no-daemon"], env, e)
                fns[f"{name}_warm"] = lambda a=argv, e=expect: _timed(a, env, e)
            times = interleaved(fns, rounds)
    finally:
        subprocess.run([PTSMC, "daemon", "stop"], env=env, capture_output=True)
        shutil.rmtree(home, ignore_errors=True)
    medians = {name: median(values) for name, values in times.items()}
    log({name: f"{value:.3f} s" for name, value in medians.items()})
    warm, cold = medians["node_list_warm"], medians["node_list_cold"]
    extra = "; ".join(f"{name.replace('_', ' ')} {medians[name + '_warm']:.2f} s warm vs "
                      f"{medians[name + '_cold']:.2f} s cold" for name in ("topic_list", "echo_unknown"))
    return {"name": "cli_node_list_warm", "times_s": times, "medians_s": medians,
            "line": summary("cli_node_list_warm", warm, "s", warm / cold, "cold (no daemon)", extra)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    emit(run(ap.parse_args(argv).rounds))
    return 0


if __name__ == "__main__":
    sys.exit(main())
