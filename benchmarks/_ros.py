"""ROS 2 plumbing of the ROS benchmarks: a private domain, process start/stop, node runners.

Processes get ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a private ``ROS_DOMAIN_ID``
(from this process's pid, 0..101) and are killed (process group) in ``finally``.

``python benchmarks/_ros.py run {sim|controller} {single|events} --ros-args ...`` runs the
project's node class with the chosen executor (SingleThreadedExecutor, as the console scripts,
or rclpy's experimental EventsExecutor) - the nodes themselves are not modified.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BIN = os.path.dirname(sys.executable)
PARAMS = os.path.join(ROOT, "params", "example4.yaml")


def domain_id() -> int:
    return os.getpid() % 102


def ros_env() -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id())
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def use_private_domain() -> None:
    """For rclpy inside this process: the same domain as the started processes."""
    os.environ.update({k: v for k, v in ros_env().items() if k.startswith("ROS_")})


@contextmanager
def processes(commands: list[list[str]], log_dir: str | None = None):
    """Start ``commands`` (own process groups, private domain); kill them all afterwards."""
    procs = []
    logs = []
    try:
        for i, cmd in enumerate(commands):
            out = subprocess.DEVNULL
            if log_dir:
                os.makedirs(log_dir, exist_ok=True)
                out = open(os.path.join(log_dir, f"proc{i}_{os.path.basename(cmd[0])}.log"), "w")
                logs.append(out)
            procs.append(subprocess.Popen(cmd, env=ros_env(), stdout=out, stderr=subprocess.STDOUT,
                                          stdin=subprocess.DEVNULL, start_new_session=True))
        yield procs
    finally:
        for p in procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + 5.0
        for p in procs:
            try:
                p.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait()
        for f in logs:
            f.close()


def node_command(which: str, executor: str, extra: list[str]) -> list[str]:
    """The command line of the sim or controller node with ``executor``: the console script
    for "single" (what users run), this module's runner for "events"."""
    if executor == "single":
        script = "sim_robot_node" if which == "sim" else "ptsmc_controller"
        return [os.path.join(BIN, script), "--ros-args", "--params-file", PARAMS, *extra]
    return [sys.executable, os.path.abspath(__file__), "run", which, executor, "--ros-args", "--params-file",
            PARAMS, *extra]


def make_executor(kind: str):
    import rclpy.executors

    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    return rclpy.executors.SingleThreadedExecutor()


def spin(executor, kind: str) -> None:
    """``executor.spin()``; for the EventsExecutor a ``spin_once`` loop: its ``spin()`` in
    rclpy 7.1.6 (Jazzy) holds the GIL and never runs a Python callback (measured: a 10 ms
    timer never fires, a subscription never receives)."""
    import rclpy

    if kind == "events":
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    else:
        executor.spin()


def _run_node(which: str, executor_kind: str, args: list[str]) -> None:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    sys.path.insert(0, ROOT)
    if which == "sim":
        from sim_robot_node.node import SimRobot as cls
    else:
        from ptsmc_ros.controller_node import PTSMCControllerNode as cls
    rclpy.init(args=args)
    node = cls()
    executor = make_executor(executor_kind)
    executor.add_node(node)
    try:
        spin(executor, executor_kind)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    if len(sys.argv) >= 4 and sys.argv[1] == "run":
        _run_node(sys.argv[2], sys.argv[3], sys.argv[4:])
    else:
        raise SystemExit(__doc__)
