"""``ptsmc demo``: the closed loop over ROS 2, recorded, measured and plotted.

Starts ``ptsmc_controller`` and ``sim_robot_node`` through their console scripts with
``--ros-args --params-file params/<scenario>.yaml`` (the simulator in lockstep, started paused
until the recorder is subscribed), records every topic to a rosbag2 bag (MCAP, written with
``rosbags``: ``ros2 bag``, PlotJuggler and Foxglove open it), stops both nodes with SIGINT,
prints the Table-2 metrics, the lockstep rate and the agreement with the offline simulation of
the same scenario, and writes plots.

Stopping, at the end or on SIGINT/SIGTERM of the demo (Ctrl-C): the nodes first (SIGINT: they
stop publishing and report how many messages they published per topic), then the recorder takes
what is still queued, then the nodes exit and the bag is closed (see :func:`run_demo`): an
interrupted run leaves a complete, readable bag of everything published up to the signal (the
summary lists the per-topic counts and any lost messages; metrics and plots are skipped).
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
import threading  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import TYPE_CHECKING, Any, Callable, Mapping  # noqa: E402

import json  # noqa: E402

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
import yaml  # noqa: E402
from rclpy.executors import Executor  # noqa: E402
from rclpy.node import HIDDEN_NODE_PREFIX, Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from rosbags.rosbag2 import Reader, StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

from ptsmc_core import metrics as M  # noqa: E402
from ptsmc_ros.process import PUBLISH_COUNTS_ENV, discovery_settings, make_executor  # noqa: E402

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
#: After the nodes exited: wall time for the recorder to take what is still queued (interrupted
#: runs get less, to exit within 2 s of the signal).
DRAIN_TIMEOUT = 10.0
DRAIN_TIMEOUT_INTERRUPTED = 1.0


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

    def drain(self, executor: Executor, published: Mapping[str, int], topics: tuple[str, ...],
              timeout: float) -> None:
        """Take queued messages until each of ``topics`` has its ``published`` count (or ``timeout``),
        then whatever else arrives within 0.1 s."""
        deadline = time.monotonic() + timeout
        while (any(self.counts.get(t, 0) < published.get(t, 0) for t in topics)
               and time.monotonic() < deadline):
            executor.spin_once(timeout_sec=0.02)
        quiet = time.monotonic() + 0.1
        while time.monotonic() < quiet:
            executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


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


#: Fast DDS repairs a sample a slow reader missed (e.g. a full shared-memory queue) when the
#: writer's next heartbeat arrives: every 3 s by default, longer than the recorder's drain after
#: an interrupt. The demo's nodes send one every 50 ms (a writer-side time, not a ROS QoS).
FASTDDS_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="ptsmc_demo_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""


def fastdds_env(out: Path) -> dict[str, str]:
    """Environment for the nodes: the profile above, unless the user gave one."""
    if os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") or os.environ.get("FASTDDS_DEFAULT_PROFILES_FILE"):
        return {}
    path = out / "fastdds_profile.xml"
    path.write_text(FASTDDS_PROFILE)
    return {"FASTRTPS_DEFAULT_PROFILES_FILE": str(path)}


def interrupt_all(processes: Mapping[str, subprocess.Popen]) -> None:
    """SIGINT every process still running."""
    for proc in processes.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)


def stop(processes: Mapping[str, subprocess.Popen], timeout: float = STOP_TIMEOUT) -> dict[str, int]:
    """SIGINT every process (again every 0.5 s: a supervised node needs two), wait, kill what is
    left after ``timeout``; exit statuses by name."""
    deadline = time.monotonic() + timeout
    while any(proc.poll() is None for proc in processes.values()) and time.monotonic() < deadline:
        interrupt_all(processes)
        for proc in processes.values():
            try:
                proc.wait(timeout=min(0.5, max(deadline - time.monotonic(), 0.01)))
            except subprocess.TimeoutExpired:
                pass
    codes = {}
    for name, proc in processes.items():
        if proc.poll() is None:
            proc.kill()
        codes[name] = proc.wait()
    return codes


class DemoError(RuntimeError):
    """A failed demo run (printed as one line)."""


class Interrupted(Exception):
    """SIGINT/SIGTERM during the run: stop the nodes, drain the recorder, close the bag."""


def _spin_until(executor: Executor, done: Callable[[], bool], timeout: float, what: str,
                alive: Callable[[], None], stop_event: threading.Event | None = None) -> None:
    deadline = time.monotonic() + timeout
    while not done():
        if stop_event is not None and stop_event.is_set():
            raise Interrupted
        alive()
        if time.monotonic() > deadline:
            raise DemoError(f"timed out after {timeout:g} s waiting for {what}")
        executor.spin_once(timeout_sec=0.02)


def read_published(paths: Mapping[str, Path]) -> dict[str, int]:
    """Messages published per topic, summed over the nodes' ``$PTSMC_PUBLISH_COUNTS`` files."""
    total: dict[str, int] = {}
    for path in paths.values():
        try:
            counts = json.loads(path.read_text())
        except (OSError, ValueError):
            continue  # the node did not exit cleanly: its counts are unknown
        for topic, n in counts.items():
            total[topic] = total.get(topic, 0) + int(n)
    return total


@dataclass
class DemoResult:
    """``counts``: messages in the bag per topic; ``published``: per topic, by the nodes (from their
    start to their exit); ``lost``: for the loop topics, published - recorded (see :func:`run_demo`).
    ``trace`` and ``plot`` are None for an interrupted run."""

    out: Path
    bag: Path
    plot: Path | None
    trace: Trace | None
    sim_seconds: float
    wall_seconds: float
    exit_codes: dict[str, int]
    counts: dict[str, int]
    published: dict[str, int]
    lost: dict[str, int]
    interrupted: bool = False


def loop_topics() -> tuple[str, ...]:
    """The topics the nodes publish only while the loop runs (from the first simulator state on)."""
    from ptsmc_ros.controller_node import MONITORS

    return ("/clock", "/joint_states", f"/{SIM_NODE}/disturbance", "/effort_controller/commands",
            *(f"/{CONTROLLER_NODE}/{name}" for name in MONITORS))


def run_demo(scenario: str, duration: float, out: Path, log: Callable[[str], None] = print,
             stop_event: threading.Event | None = None) -> DemoResult:
    """Run the closed loop for ``duration`` sim seconds; record to ``out/bag``; plot to ``out``.

    ``stop_event`` (set by the CLI's SIGINT/SIGTERM handler) ends the run early. Either way:
    (1) a SIGINT stops each node's spinning; the node writes its published messages per topic to
    ``out/<node>.published.json`` (``$PTSMC_PUBLISH_COUNTS``) and keeps its DDS participant, so
    nothing it sent is dropped in flight; (2) the recorder takes what is still queued, until it has
    every one of those messages on the loop topics (or ``DRAIN_TIMEOUT``); (3) a second SIGINT lets
    the nodes exit; (4) the bag is closed.

    Lost messages, per loop topic (:func:`loop_topics`): lost = published - recorded, where
    "published" is the node's count when it stopped at (1), i.e. every message it published up to
    the demo's SIGINT (a callback running then finishes first). Every loop-topic message is
    published after the recorder matched (the simulator starts paused and is resumed only then).
    Other topics (``/diagnostics``, ``/parameter_events``, ``/rosout``) also carry messages from
    before the recorder subscribed and have no lost count.
    """
    expected = loop_topics()
    params_file = PARAMS_DIR / f"{scenario}.yaml"
    out.mkdir(parents=True, exist_ok=True)
    bag = out / "bag"
    stop_event = stop_event or threading.Event()
    count_files = {name: out / f"{name}.published.json" for name in (CONTROLLER_NODE, SIM_NODE)}
    for path in count_files.values():
        path.unlink(missing_ok=True)
    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    processes: dict[str, subprocess.Popen] = {}
    logs = {name: open(out / f"{name}.log", "w") for name in (CONTROLLER_NODE, SIM_NODE)}
    node: Node | None = None
    executor: Executor | None = None
    recorder: Recorder | None = None
    interrupted = False
    wall = 0.0
    codes: dict[str, int] = {}
    try:
        node = rclpy.create_node(f"{HIDDEN_NODE_PREFIX}ptsmc_demo_{os.getpid()}", context=context,
                                 enable_rosout=False, start_parameter_services=False)
        executor = make_executor(context)  # the EventsExecutor: the recorder keeps up with the loop
        executor.add_node(node)
        recorder = Recorder(node, bag)
        sim_time = [0.0]
        node.create_subscription(Clock, "/clock", lambda m: sim_time.__setitem__(
            0, m.clock.sec + m.clock.nanosec * 1e-9), RECORD_QOS)
        for name, executable, overrides in (
                (CONTROLLER_NODE, "ptsmc_controller", ()),
                (SIM_NODE, "sim_robot_node", (f"duration:={duration!r}", "start_paused:=true"))):
            env = {**os.environ, PUBLISH_COUNTS_ENV: str(count_files[name]), **fastdds_env(out)}
            # own session: a terminal's Ctrl-C reaches the demo only, which stops the nodes in order
            processes[name] = subprocess.Popen(node_command(executable, params_file, *overrides), env=env,
                                               stdout=logs[name], stderr=subprocess.STDOUT, start_new_session=True)

        def alive() -> None:
            for name, proc in processes.items():
                if proc.poll() is not None:
                    raise DemoError(f"{name} exited with status {proc.returncode} (log: {out / (name + '.log')})")

        def subscribed() -> bool:
            recorder.discover()
            return recorder.ready(expected)

        def spin_until(done: Callable[[], bool], timeout: float, what: str) -> None:
            _spin_until(executor, done, timeout, what, alive, stop_event)

        wall0 = None
        try:
            log(f"starting {scenario} ({params_file}; {discovery_settings()}) ...")
            spin_until(subscribed, START_TIMEOUT, "the nodes' topics")
            # our readers have matched the writers; give the writers' side of the matching time too
            # (samples written before a writer matches a volatile reader never reach it)
            settle = time.monotonic() + MATCH_SETTLE
            spin_until(lambda: time.monotonic() > settle, START_TIMEOUT, "discovery")
            pause = node.create_client(SetBool, f"/{SIM_NODE}/pause")
            spin_until(pause.service_is_ready, START_TIMEOUT, f"/{SIM_NODE}/pause")
            future = pause.call_async(SetBool.Request(data=False))
            wall0 = time.monotonic()
            spin_until(future.done, START_TIMEOUT, "the simulator to start")
            log(f"running {duration:g} s of sim time (Ctrl-C stops early and keeps the bag) ...")
            step = load_params_file(params_file)[1]["dt_control"]
            spin_until(lambda: sim_time[0] >= duration - 0.5 * step, 60.0 + 100.0 * duration,
                       f"sim time {duration:g} s")
            wall = time.monotonic() - wall0
            # let the last command and monitors arrive, then stop the nodes
            settle = time.monotonic() + 0.5
            spin_until(lambda: time.monotonic() > settle, 5.0, "the last messages")
        except Interrupted:
            interrupted = True
            wall = time.monotonic() - wall0 if wall0 is not None else 0.0
            log(f"interrupted at sim t = {sim_time[0]:g} s: stopping the nodes, then closing the bag")
        # 1. the nodes stop publishing and report their counts (their participants stay up)
        interrupt_all(processes)
        reported = time.monotonic() + STOP_TIMEOUT
        while (any(proc.poll() is None and not count_files[name].exists() for name, proc in processes.items())
               and time.monotonic() < reported):
            executor.spin_once(timeout_sec=0.01)
        # 2. the recorder takes everything they published; 3. the nodes leave; 4. the bag is closed
        published = read_published(count_files)
        recorder.drain(executor, published, expected, DRAIN_TIMEOUT_INTERRUPTED if interrupted else DRAIN_TIMEOUT)
        codes = stop(processes)
        recorder.close()
    finally:
        stop(processes)
        if recorder is not None:
            recorder.close()
        for f in logs.values():
            f.close()
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        context.destroy()  # the DDS participant, now: the graph sees the recorder leave
    counts = dict(recorder.counts)
    lost = {t: published[t] - counts.get(t, 0) for t in expected if t in published}
    if interrupted:
        return DemoResult(out, bag, None, None, sim_time[0], wall, codes, counts, published, lost, True)
    trace = trace_from_bag(bag)
    plot = plot_trace(trace, out / "tracking.png", scenario)
    return DemoResult(out, bag, plot, trace, duration, wall, codes, counts, published, lost)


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


def counts_summary(result: DemoResult) -> str:
    """Per topic: messages in the bag, published by the nodes, lost (loop topics); a total line."""
    loop = loop_topics()
    topics = sorted(set(result.counts) | set(result.published))
    width = max(map(len, topics), default=5)
    lines = [f"  {'topic':<{width}}  {'bag':>7}  {'published':>9}  {'lost':>5}"]
    for t in topics:
        published = str(result.published[t]) if t in result.published else "-"
        lost = str(result.lost[t]) if t in result.lost else ("-" if t not in loop else "?")
        lines.append(f"  {t:<{width}}  {result.counts.get(t, 0):>7}  {published:>9}  {lost:>5}")
    total = sum(result.published.get(t, 0) for t in loop)
    unknown = [t for t in loop if t not in result.lost]
    lines.append(f"lost: {sum(result.lost.values())} of the {total} messages published on the loop topics"
                 + (f" (counts unknown for {', '.join(unknown)})" if unknown else "")
                 + "; other topics also carry messages from before the recorder subscribed")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out else _default_out(args.scenario)
    bag = out / "bag"
    if bag.exists():
        if not (bag / "metadata.yaml").is_file():
            print(f"ptsmc demo: {bag} exists and is not a bag; choose another --out", file=sys.stderr)
            return 1
        print(f"replacing the bag of a previous run in {bag}")
        shutil.rmtree(bag)
    stop_event = threading.Event()  # SIGINT/SIGTERM: an orderly early stop, not a traceback
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop_event.set())
    try:
        result = run_demo(args.scenario, args.duration, out, log=functools.partial(print, flush=True),
                          stop_event=stop_event)
    except DemoError as exc:
        print(f"ptsmc demo: {exc}", file=sys.stderr)
        return 1
    complete = all(code == 0 for code in result.exit_codes.values()) and not any(result.lost.values())
    trace = result.trace
    if trace is not None and not stop_event.is_set():
        print(f"\nTable 2 metrics over ROS ({args.scenario}, {trace.t.size} samples, "
              f"t = 0 ... {trace.t[-1]:g} s, control step {np.median(np.diff(trace.t)):g} s):")
        print(metrics_table(trace))
        print("\n".join(f"  {k}: {v}" for k, v in M.DEFINITIONS.items()))
        print("  (here the sums run over the recorded control steps, not the offline reproductions' 1e-4 s log step)")
    if trace is not None and not stop_event.is_set():
        dq, dtau, n = agreement(trace, offline_run(PARAMS_DIR / f"{args.scenario}.yaml", args.duration))
        print(f"\nlockstep vs offline simulate_robot (same steps, {n} samples): max |dq| = {dq:.3g}, "
              f"max |dtau| = {dtau:.3g}\n(the nodes' time is whole-nanosecond stamps, the offline one k*dt: 1-ulp "
              "time differences, amplified where the torque chatters)")
    if result.interrupted:
        print(f"\ninterrupted after {result.sim_seconds:g} sim s ({result.wall_seconds:.2f} wall s): "
              "no metrics or plots")
    elif result.wall_seconds > 0.0:
        print(f"lockstep rate: {result.sim_seconds / result.wall_seconds:.3g} sim s per wall s "
              f"({result.sim_seconds:g} sim s in {result.wall_seconds:.2f} wall s)")
    print(f"node exit codes: {result.exit_codes}")
    print(f"bag:   {result.bag}  ({sum(result.counts.values())} messages on {len(result.counts)} topics)")
    print(counts_summary(result))
    if result.plot is not None:
        print(f"plots: {result.plot}")
    print(f"logs:  {out}/*.log")
    if result.interrupted:  # the user wants out: skip the interpreter's module teardown (0.4 s and
        sys.stdout.flush()  # more under load); the bag, the logs and the ROS context are closed
        sys.stderr.flush()
        os._exit(0 if complete else 1)
    return 0 if complete else 1


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``demo`` command."""
    parser = subparsers.add_parser(
        "demo", help="Run the closed loop over ROS 2 (lockstep), record a bag, print metrics, plot",
        description=__doc__.splitlines()[0],
        epilog="Ctrl-C (SIGINT) or SIGTERM stops the run early: the nodes are stopped, the bag is closed "
               "complete and the per-topic message counts are printed.")
    parser.add_argument("--scenario", default="example4", choices=_scenarios(),
                        help="params/<scenario>.yaml (default: %(default)s)")
    parser.add_argument("--duration", type=float, default=5.0, metavar="S",
                        help="sim seconds to run (default: %(default)s)")
    parser.add_argument("--out", metavar="DIR", help="output directory (default: out/demo/<scenario>_<time>)")
    parser.set_defaults(func=_main)
