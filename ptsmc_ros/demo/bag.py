"""rosbag2 recording and reading for the demo (``rosbags``: ``ros2 bag``, PlotJuggler and Foxglove open it)."""
from __future__ import annotations

import functools
import importlib
import struct
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from ptsmc_core.scenario import CONTROLLER_NODE
from ptsmc_core.scenario.names import STALE_FRAME, STAMPED_COMMAND_TOPIC, STATE_TOPIC
from ptsmc_ros.runtime.hotloop import HotLoop, HotSubscription

#: The recorder's readers keep everything until the bag writer has taken it.
RECORD_QOS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
_CLOCK = struct.Struct("<iI")


@functools.cache
def typestore() -> Any:
    """The rosbags type store of ROS 2 Jazzy (message definitions, CDR)."""
    return get_typestore(Stores.ROS2_JAZZY)


class Recorder:
    """Records every topic of the graph to a rosbag2 bag, in a thread of its own.

    The topics are raw rcl subscriptions waited on by a :class:`~ptsmc_ros.runtime.hotloop.HotLoop`
    (no executor per message: a loop at 1 kHz publishes ~15 topics, 15 000 messages a second).
    ``discover()`` subscribes to the topics that appeared (from any thread); ``counts`` per topic;
    ``sim_time``: the latest ``/clock`` recorded [s]. Log times are receive times (wall clock).
    """

    def __init__(self, node: Node, bag: Path, storage: StoragePlugin = StoragePlugin.MCAP) -> None:
        self.node = node
        self.lock = threading.Lock()
        self.writer = Writer(bag, version=Writer.VERSION_LATEST, storage_plugin=storage)
        self.writer.open()
        self.connections: dict[str, Any] = {}
        self.subscriptions: dict[str, HotSubscription] = {}
        self.counts: dict[str, int] = {}
        self.skipped: set[str] = set()
        self.sim_time = 0.0
        self._hot = HotLoop(node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._hot.run, args=(self, self._stop), name="recorder", daemon=True)
        self._thread.start()

    def tick(self, now: float) -> None:
        return None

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
            with self.lock:
                self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=typestore())
                self.counts[topic] = 0
            self.subscriptions[topic] = self._hot.subscribe(cls, topic, RECORD_QOS, self._writer_for(topic))

    def _writer_for(self, topic: str) -> Callable[[list[bytes]], None]:
        connection = self.connections[topic]
        clock = topic == "/clock"

        def write(messages: list[bytes]) -> None:  # in the recorder's thread, under self.lock
            now = time.time_ns()
            for data in messages:
                self.writer.write(connection, now, data)
            self.counts[topic] += len(messages)
            if clock:
                sec, nanosec = _CLOCK.unpack_from(messages[-1], 4)
                self.sim_time = sec + nanosec * 1e-9
        return write

    def ready(self, topics: tuple[str, ...]) -> bool:
        """Subscribed to each of ``topics`` and matched with its publisher."""
        return all(t in self.subscriptions and self.subscriptions[t].publisher_count() > 0 for t in topics)

    def drain(self, published: Mapping[str, int], topics: tuple[str, ...], timeout: float) -> None:
        """Wait until each of ``topics`` has its ``published`` count (or ``timeout``), then whatever
        else arrives within 0.1 s."""
        deadline = time.monotonic() + timeout
        while any(self.counts.get(t, 0) < published.get(t, 0) for t in topics) and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.1)

    def close(self) -> None:
        """Stop recording and close the bag."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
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
    """The loop's signals by stamp: q (joint_states), q_d, e (the controller's monitors) and tau (its
    stamped commands; the stale output, which answers no state, left out)."""
    topics = (STATE_TOPIC, *(f"/{CONTROLLER_NODE}/{n}" for n in ("reference", "error")), STAMPED_COMMAND_TOPIC)
    msgs = read_bag(bag, topics)
    msgs[STAMPED_COMMAND_TOPIC] = [m for m in msgs[STAMPED_COMMAND_TOPIC] if m.header.frame_id != STALE_FRAME]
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
