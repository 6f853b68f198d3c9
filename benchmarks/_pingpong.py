"""The ROS lockstep floor: the JointState -> Float64MultiArray round trip, no computation.

    python _pingpong.py sim EXECUTOR N_ROUND_TRIPS NV   # publishes states, waits for each command
    python _pingpong.py ctrl EXECUTOR NV                # answers each state with a command

Same topics, message types and QoS as sim_robot_node / ptsmc_controller. The ``sim`` side
prints one JSON line (round trips, wall time, rate) when done and exits.
"""
from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

STATE_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
DT_NS = 1_000_000  # 1 kHz control period


sys.path.insert(0, __file__.rsplit("/", 1)[0])
from _ros import make_executor, spin  # noqa: E402


class Ctrl(Node):
    def __init__(self, nv: int) -> None:
        super().__init__("pingpong_ctrl")
        self.zeros = [0.0] * nv
        self.pub = self.create_publisher(Float64MultiArray, "/effort_controller/commands", COMMAND_QOS)
        self.create_subscription(JointState, "/joint_states", self.on_state, STATE_QOS)

    def on_state(self, msg: JointState) -> None:
        self.pub.publish(Float64MultiArray(data=self.zeros))


class Sim(Node):
    def __init__(self, n: int, nv: int) -> None:
        super().__init__("pingpong_sim")
        self.n, self.k = n, 0
        self.names = [f"joint{i + 1}" for i in range(nv)]
        self.q = [0.0] * nv
        self.pub = self.create_publisher(JointState, "/joint_states", STATE_QOS)
        self.sub = self.create_subscription(Float64MultiArray, "/effort_controller/commands", self.on_cmd, COMMAND_QOS)
        self.started = False
        self.limit_s = 30.0
        self.t0 = None
        self.done = False
        self.create_timer(0.01, self.watch)

    def publish(self) -> None:
        msg = JointState(name=self.names, position=self.q, velocity=self.q, effort=self.q)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self.k * DT_NS, 1_000_000_000)
        self.pub.publish(msg)

    def watch(self) -> None:
        if self.started and not self.done and time.perf_counter() - self.t0 > self.limit_s:
            self.finish(complete=False)
            return
        if not self.started and self.sub.get_publisher_count() > 0 and self.pub.get_subscription_count() > 0:
            self.started = True
            time.sleep(0.5)  # let discovery settle on both sides
            self.t0 = time.perf_counter()
            self.publish()

    def on_cmd(self, msg: Float64MultiArray) -> None:
        if not self.started or self.done:
            return
        self.k += 1
        if self.k >= self.n:
            self.finish(complete=True)
        else:
            self.publish()

    def finish(self, complete: bool) -> None:
        wall = time.perf_counter() - self.t0
        self.done = True
        print(json.dumps({"round_trips": self.k, "wall_s": wall, "round_trips_per_s": self.k / wall,
                          "sim_s_per_wall_s": self.k * DT_NS * 1e-9 / wall, "complete": complete}), flush=True)
        rclpy.try_shutdown()  # ends the spin loop


def main() -> None:
    role, kind = sys.argv[1], sys.argv[2]
    rclpy.init()
    node = Sim(int(sys.argv[3]), int(sys.argv[4])) if role == "sim" else Ctrl(int(sys.argv[3]))
    ex = make_executor(kind)
    ex.add_node(node)
    try:
        spin(ex, kind)
    except (KeyboardInterrupt, SystemExit, ExternalShutdownException):
        pass
    finally:
        try:
            ex.shutdown()
            node.destroy_node()
        except Exception:
            pass
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
