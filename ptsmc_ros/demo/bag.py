"""rosbag2 recording and reading for the demo (``rosbags``: ``ros2 bag``, PlotJuggler and Foxglove open it)."""
from __future__ import annotations

import functools
import importlib
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from ptsmc_core.scenario import CONTROLLER_NODE

#: The recorder's readers keep everything until the bag writer has taken it.
RECORD_QOS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)


@functools.cache
def typestore() -> Any:
    """The rosbags type store of ROS 2 Jazzy (message definitions, CDR)."""
    return get_typestore(Stores.ROS2_JAZZY)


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
