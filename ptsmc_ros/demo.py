"""``ptsmc demo``: the closed loop over ROS 2, recorded, measured and plotted.

Starts ``ptsmc_controller`` and ``sim_robot_node`` through their console scripts with
``--ros-args --params-file params/<scenario>.yaml`` (the simulator in lockstep, started paused
until the recorder is subscribed), records every topic to a rosbag2 bag (MCAP, written with
``rosbags``: ``ros2 bag``, PlotJuggler and Foxglove open it), stops both nodes with SIGINT,
prints the Table-2 metrics, the lockstep rate and the agreement with the offline simulation of
the same scenario, and writes plots.
"""
from __future__ import annotations

import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import argparse  # noqa: E402
import functools  # noqa: E402
import importlib  # noqa: E402
import shutil  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import TYPE_CHECKING, Any, Callable, Mapping  # noqa: E402

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
import yaml  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import HIDDEN_NODE_PREFIX, Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from rosbags.rosbag2 import Reader, StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

from ptsmc_core import metrics as M  # noqa: E402

if TYPE_CHECKING:
    from ptsmc_core.sim.robot import RobotRun

# The nodes, the models and matplotlib are imported where they are used: ``ptsmc param``
# and the other verbs import this module to register ``demo`` and must start quickly.
CONTROLLER_NODE = "ptsmc_controller"
SIM_NODE = "sim_robot"
PARAMS_DIR = Path(__file__).resolve().parents[1] / "params"
#: The recorder's readers keep everything until the bag writer has taken it.
RECORD_QOS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
START_TIMEOUT = 30.0
MATCH_SETTLE = 1.0
STOP_TIMEOUT = 10.0


@functools.cache
def typestore() -> Any:
    """The rosbags type store of ROS 2 Jazzy (message definitions, CDR)."""
    return get_typestore(Stores.ROS2_JAZZY)


# -- the scenario, offline ---------------------------------------------------------------------
def load_params_file(path: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """(controller values, sim values) of a params file, validated by the node schemas."""
    from ptsmc_ros.controller_node import CONTROLLER_NODE_SCHEMA
    from sim_robot_node.schema import SIM_SCHEMA

    content = yaml.safe_load(Path(path).read_text())

    def section(node: str, schema) -> dict[str, Any]:
        values = (content.get(node) or {}).get("ros__parameters") or {}
        return schema.validate({k: v for k, v in values.items() if k in schema})

    return section(CONTROLLER_NODE, CONTROLLER_NODE_SCHEMA), section(SIM_NODE, SIM_SCHEMA)


def offline_run(path: Path, duration: float) -> "RobotRun":
    """:func:`simulate_robot` on the scenario of a params file, with the nodes' step sizes."""
    from ptsmc_core.robot_control.factory import make_controller
    from ptsmc_core.sim.robot import simulate_robot
    from ptsmc_ros.controller_node import parameter_reference
    from ptsmc_ros.parameters import build_robot_model
    from sim_robot_node.schema import make_sim_disturbance

    cv, sv = load_params_file(path)
    plant, nominal = build_robot_model(sv), build_robot_model(cv)
    q0 = np.array(sv["q0"] or plant.home, dtype=float)
    dq0 = np.array(sv["dq0"] or np.zeros(plant.nv), dtype=float)
    return simulate_robot(
        plant, make_controller(cv["controller"], nominal, cv), parameter_reference(cv, nominal.nv, q0), q0, dq0,
        duration, disturbance=make_sim_disturbance(sv["disturbance"], plant.nv), dt_control=sv["dt_control"],
        dt_plant=sv["dt_plant"], effort_limit=sv["effort_limit"] or plant.effort_limit)


# -- recording ---------------------------------------------------------------------------------
class Recorder:
    """Subscribes (serialized) to every topic in the graph and writes it to a rosbag2 bag."""

    def __init__(self, node: Node, bag: Path) -> None:
        self.node = node
        self.writer = Writer(bag, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections: dict[str, Any] = {}
        self.subscriptions: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.skipped: set[str] = set()

    def discover(self) -> None:
        """Subscribe to topics that appeared since the last call."""
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.subscriptions or topic in self.skipped:
                continue
            msgtype = types[0]
            if len(types) != 1 or msgtype not in typestore().types:
                self.skipped.add(topic)
                continue
            package, _, name = msgtype.split("/")
            cls = getattr(importlib.import_module(f"{package}.msg"), name)
            self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=typestore())
            self.counts[topic] = 0
            self.subscriptions[topic] = self.node.create_subscription(
                cls, topic, self._writer_for(topic), RECORD_QOS, raw=True)

    def _writer_for(self, topic: str) -> Callable[[bytes], None]:
        connection = self.connections[topic]

        def write(data: bytes) -> None:
            self.writer.write(connection, time.time_ns(), data)
            self.counts[topic] += 1
        return write

    def ready(self, topics: tuple[str, ...]) -> bool:
        """Subscribed to each of ``topics`` and matched with its publisher."""
        return all(t in self.subscriptions and self.subscriptions[t].get_publisher_count() > 0 for t in topics)

    def close(self) -> None:
        self.writer.close()


def read_bag(bag: Path, topics: tuple[str, ...]) -> dict[str, list[Any]]:
    """Deserialized messages of ``topics``, in bag order."""
    out: dict[str, list[Any]] = {t: [] for t in topics}
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic in out]
        for connection, _, data in reader.messages(connections=connections):
            out[connection.topic].append(typestore().deserialize_cdr(data, connection.msgtype))
    return out


@dataclass
class Trace:
    """Stamped arrays from the bag, one row per control step (by /joint_states stamp)."""

    t: np.ndarray
    q: np.ndarray
    q_d: np.ndarray
    e: np.ndarray
    tau: np.ndarray


def _stamp(msg: Any) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def trace_from_bag(bag: Path) -> Trace:
    """The loop's signals by stamp: q (joint_states), q_d, e and tau (the controller's topics)."""
    topics = ("/joint_states", *(f"/{CONTROLLER_NODE}/{n}" for n in ("reference", "error", "command")))
    msgs = read_bag(bag, topics)
    by_stamp = [{_stamp(m): m for m in msgs[t]} for t in topics]
    stamps = sorted(set.intersection(*(set(d) for d in by_stamp)))
    states, refs, errors, commands = ([d[s] for s in stamps] for d in by_stamp)
    return Trace(
        t=np.array(stamps) * 1e-9,
        q=np.array([m.position for m in states]),
        q_d=np.array([m.position for m in refs]),
        e=np.array([m.position for m in errors]),
        tau=np.array([m.effort for m in commands]),
    )


# -- processes -----------------------------------------------------------------------------------
def node_command(executable: str, params_file: Path, *overrides: str) -> list[str]:
    """``<venv>/bin/<executable> --ros-args --params-file <file> [-p name:=value ...]``."""
    extra = [arg for o in overrides for arg in ("-p", o)]
    return [str(Path(sys.executable).parent / executable), "--ros-args", "--params-file", str(params_file), *extra]


def stop(processes: Mapping[str, subprocess.Popen], timeout: float = STOP_TIMEOUT) -> dict[str, int]:
    """SIGINT every process, wait, kill what is left; exit statuses by name."""
    for proc in processes.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    codes = {}
    deadline = time.monotonic() + timeout
    for name, proc in processes.items():
        try:
            codes[name] = proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            proc.kill()
            codes[name] = proc.wait()
    return codes


class DemoError(RuntimeError):
    """A failed demo run (printed as one line)."""


def _spin_until(executor: SingleThreadedExecutor, done: Callable[[], bool], timeout: float, what: str,
                alive: Callable[[], None]) -> None:
    deadline = time.monotonic() + timeout
    while not done():
        alive()
        if time.monotonic() > deadline:
            raise DemoError(f"timed out after {timeout:g} s waiting for {what}")
        executor.spin_once(timeout_sec=0.02)


@dataclass
class DemoResult:
    out: Path
    bag: Path
    plot: Path
    trace: Trace
    sim_seconds: float
    wall_seconds: float
    exit_codes: dict[str, int]
    counts: dict[str, int]


def run_demo(scenario: str, duration: float, out: Path, log: Callable[[str], None] = print) -> DemoResult:
    """Run the closed loop for ``duration`` sim seconds; record to ``out/bag``; plot to ``out``."""
    from ptsmc_ros.controller_node import MONITORS

    expected = ("/clock", "/joint_states", f"/{SIM_NODE}/disturbance", "/effort_controller/commands",
                *(f"/{CONTROLLER_NODE}/{name}" for name in MONITORS))
    params_file = PARAMS_DIR / f"{scenario}.yaml"
    out.mkdir(parents=True, exist_ok=True)
    bag = out / "bag"
    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    processes: dict[str, subprocess.Popen] = {}
    logs = {name: open(out / f"{name}.log", "w") for name in (CONTROLLER_NODE, SIM_NODE)}
    try:
        node = rclpy.create_node(f"{HIDDEN_NODE_PREFIX}ptsmc_demo_{os.getpid()}", context=context,
                                 enable_rosout=False, start_parameter_services=False)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        recorder = Recorder(node, bag)
        sim_time = [0.0]
        node.create_subscription(Clock, "/clock", lambda m: sim_time.__setitem__(
            0, m.clock.sec + m.clock.nanosec * 1e-9), RECORD_QOS)
        processes[CONTROLLER_NODE] = subprocess.Popen(
            node_command("ptsmc_controller", params_file), stdout=logs[CONTROLLER_NODE], stderr=subprocess.STDOUT)
        processes[SIM_NODE] = subprocess.Popen(
            node_command("sim_robot_node", params_file, f"duration:={duration!r}", "start_paused:=true"),
            stdout=logs[SIM_NODE], stderr=subprocess.STDOUT)

        def alive() -> None:
            for name, proc in processes.items():
                if proc.poll() is not None:
                    raise DemoError(f"{name} exited with status {proc.returncode} (log: {out / (name + '.log')})")

        def subscribed() -> bool:
            recorder.discover()
            return recorder.ready(expected)

        log(f"starting {scenario} ({params_file}) ...")
        _spin_until(executor, subscribed, START_TIMEOUT, "the nodes' topics", alive)
        # our readers have matched the writers; give the writers' side of the matching time too
        # (samples written before a writer matches a volatile reader never reach it)
        settle = time.monotonic() + MATCH_SETTLE
        _spin_until(executor, lambda: time.monotonic() > settle, START_TIMEOUT, "discovery", alive)
        pause = node.create_client(SetBool, f"/{SIM_NODE}/pause")
        _spin_until(executor, pause.service_is_ready, START_TIMEOUT, f"/{SIM_NODE}/pause", alive)
        future = pause.call_async(SetBool.Request(data=False))
        wall0 = time.monotonic()
        _spin_until(executor, future.done, START_TIMEOUT, "the simulator to start", alive)
        step = load_params_file(params_file)[1]["dt_control"]
        _spin_until(executor, lambda: sim_time[0] >= duration - 0.5 * step, 60.0 + 100.0 * duration,
                    f"sim time {duration:g} s", alive)
        wall = time.monotonic() - wall0
        # let the last command and monitors arrive, then stop the nodes
        settle = time.monotonic() + 0.5
        _spin_until(executor, lambda: time.monotonic() > settle, 5.0, "the last messages", alive)
        codes = stop(processes)
        recorder.discover()
        executor.spin_once(timeout_sec=0.1)
        recorder.close()
    finally:
        stop(processes)
        for f in logs.values():
            f.close()
        rclpy.try_shutdown(context=context)
    trace = trace_from_bag(bag)
    plot = plot_trace(trace, out / "tracking.png", scenario)
    return DemoResult(out, bag, plot, trace, duration, wall, codes, dict(recorder.counts))


# -- reporting -----------------------------------------------------------------------------------
def plot_trace(trace: Trace, path: Path, title: str) -> Path:
    """q vs q_d, e and tau per joint (three stacked panels)."""
    from ptsmc_core.reproduce.plotting import new_figure, save

    fig, (ax_q, ax_e, ax_tau) = new_figure(3, sharex=True)
    for j in range(trace.q.shape[1]):
        line, = ax_q.plot(trace.t, trace.q[:, j], label=f"q{j + 1}")
        ax_q.plot(trace.t, trace.q_d[:, j], ls="--", color=line.get_color(), label=f"q_d{j + 1}")
        ax_e.plot(trace.t, trace.e[:, j], color=line.get_color(), label=f"e{j + 1}")
        ax_tau.plot(trace.t, trace.tau[:, j], color=line.get_color(), label=f"tau{j + 1}")
    ax_e.set_yscale("symlog", linthresh=1e-4)
    ax_q.set_ylabel("q, q_d")
    ax_e.set_ylabel("e = q - q_d")
    ax_tau.set_ylabel("tau")
    ax_tau.set_xlabel("sim time (s)")
    ax_q.set_title(f"ptsmc demo: {title} (recorded over ROS 2)")
    for ax in (ax_q, ax_e, ax_tau):
        ax.legend(fontsize=7, ncol=4)
    return save(fig, path)


def metrics_table(trace: Trace) -> str:
    """Table 2's metrics per joint (definitions of ptsmc_core.metrics, at the control step)."""
    rows = M.metrics_from_arrays(trace.t, trace.e, trace.tau)
    keys = ("ts", "e_ss", "tau_max", "iae", "eci")
    lines = ["| joint | ts (s) | e_ss | tau_max | IAE | ECI |", "|---|---|---|---|---|---|"]
    for j, row in enumerate(rows):
        cells = ["not settled" if row[k] is None else f"{row[k]:.4g}" for k in keys]
        lines.append(f"| {j + 1} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def agreement(trace: Trace, run: "RobotRun") -> tuple[float, float, int]:
    """(max |Δq|, max |Δτ|, samples compared) between the recording and an offline run."""
    index = {round(t * 1e9): i for i, t in enumerate(run.t)}
    pairs = [(k, index[round(t * 1e9)]) for k, t in enumerate(trace.t) if round(t * 1e9) in index]
    rec, off = (np.array(p) for p in zip(*pairs))
    dq = float(np.max(np.abs(trace.q[rec] - run.q[off])))
    dtau = float(np.max(np.abs(trace.tau[rec] - run.tau[off])))
    return dq, dtau, len(pairs)


def _default_out(scenario: str) -> Path:
    return Path("out") / "demo" / f"{scenario}_{time.strftime('%Y%m%d-%H%M%S')}"


def _scenarios() -> list[str]:
    return sorted(p.stem for p in PARAMS_DIR.glob("*.yaml"))


def _main(args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out else _default_out(args.scenario)
    bag = out / "bag"
    if bag.exists():
        if not (bag / "metadata.yaml").is_file():
            print(f"ptsmc demo: {bag} exists and is not a bag; choose another --out", file=sys.stderr)
            return 1
        print(f"replacing the bag of a previous run in {bag}")
        shutil.rmtree(bag)
    try:
        result = run_demo(args.scenario, args.duration, out)
    except DemoError as exc:
        print(f"ptsmc demo: {exc}", file=sys.stderr)
        return 1
    trace = result.trace
    print(f"\nTable 2 metrics over ROS ({args.scenario}, {trace.t.size} samples, "
          f"t = 0 ... {trace.t[-1]:g} s, control step {np.median(np.diff(trace.t)):g} s):")
    print(metrics_table(trace))
    print("\n".join(f"  {k}: {v}" for k, v in M.DEFINITIONS.items()))
    print("  (here the sums run over the recorded control steps, not the offline reproductions' 1e-4 s log step)")
    dq, dtau, n = agreement(trace, offline_run(PARAMS_DIR / f"{args.scenario}.yaml", args.duration))
    print(f"\nlockstep vs offline simulate_robot (same steps, {n} samples): max |dq| = {dq:.3g}, "
          f"max |dtau| = {dtau:.3g}\n(the nodes' time is whole-nanosecond stamps, the offline one k*dt: 1-ulp "
          "time differences, amplified where the torque chatters)")
    print(f"lockstep rate: {result.sim_seconds / result.wall_seconds:.3g} sim s per wall s "
          f"({result.sim_seconds:g} sim s in {result.wall_seconds:.2f} wall s)")
    print(f"node exit codes: {result.exit_codes}")
    print(f"bag:   {result.bag}  ({sum(result.counts.values())} messages on {len(result.counts)} topics)")
    print(f"plots: {result.plot}")
    print(f"logs:  {out}/*.log")
    return 0 if all(code == 0 for code in result.exit_codes.values()) else 1


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``demo`` command."""
    parser = subparsers.add_parser(
        "demo", help="Run the closed loop over ROS 2 (lockstep), record a bag, print metrics, plot",
        description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="example4", choices=_scenarios(),
                        help="params/<scenario>.yaml (default: %(default)s)")
    parser.add_argument("--duration", type=float, default=5.0, metavar="S",
                        help="sim seconds to run (default: %(default)s)")
    parser.add_argument("--out", metavar="DIR", help="output directory (default: out/demo/<scenario>_<time>)")
    parser.set_defaults(func=_main)
