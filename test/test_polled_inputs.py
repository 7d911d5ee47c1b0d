"""Inputs a real-time thread takes itself (grasp_control.nodes.common.PolledCallbackGroup /
take_latest): the executor must neither wait on nor run them, and the owner gets the newest
message. Real rclpy entities in this process, over DDS."""
import threading
import time

import pytest
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int32

import ros_harness  # noqa: F401  (this session's ROS_DOMAIN_ID, localhost-only discovery)
from grasp_control.nodes.common import PolledCallbackGroup, take_latest


@pytest.fixture
def ctx_node():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("polled_inputs_test", context=ctx)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=ctx)


def test_executor_never_runs_a_polled_subscription_and_take_latest_returns_the_newest(ctx_node):
    node = ctx_node
    q = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    polled_calls, normal_calls = [], []
    polled = node.create_subscription(Int32, "/polled_test/a", polled_calls.append, q,
                                      callback_group=PolledCallbackGroup())
    node.create_subscription(Int32, "/polled_test/a", normal_calls.append, q)
    pub = node.create_publisher(Int32, "/polled_test/a", q)
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() < 2:
        assert time.monotonic() < deadline, "the two subscriptions were not matched"
        time.sleep(0.05)
    ex = rclpy.executors.SingleThreadedExecutor(context=node.context)
    ex.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)
    th = threading.Thread(target=spin)
    th.start()
    try:
        for i in range(3):
            pub.publish(Int32(data=i))
        deadline = time.monotonic() + 10.0
        while len(normal_calls) < 3:       # the executor delivered the ordinary subscription ...
            assert time.monotonic() < deadline, f"executor delivered {len(normal_calls)} of 3"
            time.sleep(0.01)
        time.sleep(0.3)
        assert polled_calls == []          # ... but never ran (nor took from) the polled one
        got = take_latest(polled)          # the owner gets the newest of the three, older dropped
        assert got is not None and got.data == 2
        assert take_latest(polled) is None  # and nothing is left: it never blocks
    finally:
        stop.set()
        th.join(2.0)
        ex.shutdown()
