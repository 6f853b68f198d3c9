"""ROS 2 plumbing of the ROS benchmarks: a private domain, process start/stop, node runners.

Processes get ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a private ``ROS_DOMAIN_ID``
(from this process's pid, 0..101) and are killed (process group) in ``finally``.

``python benchmarks/_ros.py run {sim|controller} EXECUTOR [--code DIR] --ros-args ...`` runs the
project's node with the chosen executor loop - the nodes themselves are not modified:

- ``events``: the node's own ``main`` (``ptsmc_ros.runtime.process.run_node``: rclpy's experimental
  EventsExecutor in a ``spin_once(timeout_sec=0.1)`` loop; its ``spin()`` never runs a Python
  callback in rclpy 7.1.6, see :func:`spin`), what the console scripts run;
- ``single``: a SingleThreadedExecutor in the same ``spin_once`` loop (the nodes' earlier loop;
  ``PTSMC_EXECUTOR=single`` selects it in the console scripts too);
- ``spin``: a SingleThreadedExecutor's ``spin()`` (no timeout: no timer per wait).

``--code DIR`` puts DIR first on ``sys.path``: its ``ptsmc_ros`` / ``sim_robot_node`` packages
replace the working tree's (before/after comparisons of the nodes in one benchmark run).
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
EXECUTORS = ("single", "spin", "events")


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


def node_command(which: str, executor: str, extra: list[str], code: str | None = None) -> list[str]:
    """The command line of the sim or controller node with ``executor``: the console script
    for "events" (what users run), this module's runner otherwise or with ``code``."""
    if executor == "events" and code is None:
        script = "sim_robot_node" if which == "sim" else "ptsmc_controller"
        return [os.path.join(BIN, script), "--ros-args", "--params-file", PARAMS, *extra]
    return [sys.executable, os.path.abspath(__file__), "run", which, executor,
            *(["--code", os.path.abspath(code)] if code else []), "--ros-args", "--params-file", PARAMS, *extra]


def make_executor(kind: str):
    import rclpy.executors

    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    return rclpy.executors.SingleThreadedExecutor()


def spin(executor, kind: str) -> None:
    """The executor loop of ``kind``. "single" is ``run_node``'s loop (``spin_once`` with a 0.1 s
    timeout, so that a stop flag is checked); the EventsExecutor runs in the same loop: its
    ``spin()`` in rclpy 7.1.6 (Jazzy) never runs a Python callback (measured: a 10 ms timer
    never fires, a subscription never receives, and ``rclpy.shutdown()`` does not end it)."""
    import rclpy

    if kind == "spin":
        executor.spin()
    else:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)


def _node_module(which: str):
    if which == "sim":
        import sim_robot_node.node as module
    else:
        import ptsmc_ros.controller.node as module
    return module


def _run_node(which: str, executor_kind: str, args: list[str]) -> None:
    """"single"/"events": the node's own ``main`` with that executor. "spin": as ``run_node``
    but with ``SingleThreadedExecutor.spin()``; SIGINT/SIGTERM set a flag that a watcher thread
    turns into a shutdown (rclpy's own handler shuts the context down under a running callback)."""
    import threading

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    module = _node_module(which)
    if executor_kind in ("single", "events"):  # the console script's own loop, with that executor
        os.environ["PTSMC_EXECUTOR"] = executor_kind  # ptsmc_ros.runtime.process.EXECUTOR_ENV
        module.main(args)
        return
    cls = module.SimRobot if which == "sim" else module.PTSMCControllerNode
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = cls()
    executor = make_executor(executor_kind)
    executor.add_node(node)
    try:
        threading.Thread(target=lambda: (stop.wait(), rclpy.try_shutdown()), daemon=True).start()
        executor.spin()
    except ExternalShutdownException:
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    if len(sys.argv) >= 4 and sys.argv[1] == "run":
        argv = sys.argv[4:]
        code = ROOT
        if argv[:1] == ["--code"]:
            code, argv = argv[1], argv[2:]
        sys.path.insert(0, code)
        _run_node(sys.argv[2], sys.argv[3], argv)
    else:
        raise SystemExit(__doc__)
