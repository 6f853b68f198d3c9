"""The node loop (ptsmc_ros.runtime.hotloop) with a real rclpy node: a callback of the background
executor that raises is logged and counted, and the executor goes on serving the node's other
entities (a failure once stopped every service and parameter of the simulator)."""
from __future__ import annotations

import threading
import time

import pytest
import rclpy
from std_msgs.msg import String
from std_srvs.srv import Trigger

from ptsmc_ros.runtime.hotloop import HotLoop
from support.ros import DOMAIN_ID

pytestmark = pytest.mark.ros


class _Node(rclpy.node.Node):
    lock = threading.Lock()

    def tick(self, now: float) -> float:
        return now + 0.05


def test_a_failing_callback_is_counted_and_the_executor_goes_on() -> None:
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    try:
        node = _Node("hotloop_test", context=context)
        served: list[str] = []
        node.create_subscription(String, "~/boom", lambda m: 1 / 0, 10)
        node.create_service(Trigger, "~/ping", lambda req, res: (served.append("ping"), res)[1])
        loop, stop = HotLoop(node), threading.Event()
        thread = threading.Thread(target=loop.run, args=(node, stop))
        thread.start()
        client_node = rclpy.create_node("hotloop_client", context=context)
        pub = client_node.create_publisher(String, "/hotloop_test/boom", 10)
        ping = client_node.create_client(Trigger, "/hotloop_test/ping")
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(client_node)
        try:
            deadline = time.monotonic() + 10.0
            while loop.callback_errors < 2 and time.monotonic() < deadline:
                pub.publish(String(data="x"))
                executor.spin_once(timeout_sec=0.1)
            assert loop.callback_errors >= 2  # the thread survived the first failure
            assert loop.last_callback_error == "ZeroDivisionError: division by zero"
            assert ping.wait_for_service(timeout_sec=10.0)
            future = ping.call_async(Trigger.Request())
            executor.spin_until_future_complete(future, timeout_sec=10.0)
            assert future.done() and served == ["ping"]
        finally:
            stop.set()
            loop.wake()
            thread.join(timeout=10.0)
            executor.shutdown()
            client_node.destroy_node()
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
