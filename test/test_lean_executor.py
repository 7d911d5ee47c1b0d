"""grasp_control.nodes.executor.LeanExecutor against rclpy's SingleThreadedExecutor (the oracle):
the same node, the same traffic, the same callbacks must run — subscriptions in publication
order, timers, guard conditions, the parameter services, entities created or destroyed while
spinning, QoS events, PolledCallbackGroup — and a coroutine callback is an error, not a silent
skip. Real rclpy entities in this process, over DDS."""
import threading
import time

import pytest
import rclpy
from rcl_interfaces.msg import Parameter, ParameterValue, ParameterType
from rcl_interfaces.srv import SetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int32

import ros_harness  # noqa: F401  (this session's ROS_DOMAIN_ID, localhost-only discovery)
from grasp_control.nodes.common import PolledCallbackGroup
from grasp_control.nodes.executor import EVENTS_PERIOD, LeanExecutor

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
EXECUTORS = {"rclpy": rclpy.executors.SingleThreadedExecutor, "lean": LeanExecutor}


@pytest.fixture(params=sorted(EXECUTORS))
def spun(request):
    """(node, executor, spin-thread stopper): a node spun by the executor under test in a thread."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node(f"lean_executor_test_{request.param}", context=ctx)
    ex = EXECUTORS[request.param](context=ctx)
    ex.add_node(node)
    stop = threading.Event()
    errors = []

    def spin():
        while not stop.is_set() and ctx.ok():
            try:
                ex.spin_once(timeout_sec=0.02)
            except Exception as exc:        # what the executor raised, for the test to see
                errors.append(exc)
                return
    th = threading.Thread(target=spin, daemon=True)
    th.start()
    yield node, errors
    stop.set()
    th.join(2.0)
    ex.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=ctx)


def _until(pred, what, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


def _matched(pub, n=1):
    _until(lambda: pub.get_subscription_count() >= n, "the subscription to match")


def test_every_message_is_delivered_in_order_and_timers_and_guard_conditions_run(spun):
    node, errors = spun
    got, ticks, guarded = [], [], []
    node.create_subscription(Int32, "/lean_test/a", lambda m: got.append(m.data), RELIABLE)
    pub = node.create_publisher(Int32, "/lean_test/a", RELIABLE)
    _matched(pub)
    for i in range(50):                     # a burst: several queued per wake-up
        pub.publish(Int32(data=i))
    _until(lambda: len(got) == 50, "50 messages")
    assert got == list(range(50))
    node.create_timer(0.05, lambda: ticks.append(time.monotonic()))     # created while spinning
    _until(lambda: len(ticks) >= 5, "5 timer ticks")
    periods = [b - a for a, b in zip(ticks, ticks[1:])]
    assert all(0.02 < p < 0.5 for p in periods), periods
    gc = node.create_guard_condition(lambda: guarded.append(1))
    time.sleep(0.1)
    gc.trigger()
    _until(lambda: guarded == [1], "the guard condition's callback")
    time.sleep(0.2)
    assert guarded == [1]                   # once per trigger
    assert errors == []


def test_a_destroyed_subscription_is_no_longer_run_and_a_polled_one_never(spun):
    node, errors = spun
    a, b, polled = [], [], []
    sub_a = node.create_subscription(Int32, "/lean_test/b", lambda m: a.append(m.data), RELIABLE)
    node.create_subscription(Int32, "/lean_test/b", lambda m: b.append(m.data), RELIABLE)
    node.create_subscription(Int32, "/lean_test/b", lambda m: polled.append(m.data), RELIABLE,
                             callback_group=PolledCallbackGroup())
    pub = node.create_publisher(Int32, "/lean_test/b", RELIABLE)
    _matched(pub, 3)
    pub.publish(Int32(data=1))
    _until(lambda: a == [1] and b == [1], "both subscriptions")
    node.destroy_subscription(sub_a)
    time.sleep(0.2)
    pub.publish(Int32(data=2))
    _until(lambda: b == [1, 2], "the remaining subscription")
    time.sleep(0.2)
    assert a == [1] and polled == [] and errors == []


def test_the_parameter_services_answer(spun):
    node, errors = spun
    node.declare_parameter("gain", 1.0)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        client_node = rclpy.create_node("lean_executor_test_client", context=ctx)
        cli = client_node.create_client(SetParameters, f"/{node.get_name()}/set_parameters")
        assert cli.wait_for_service(timeout_sec=10.0)
        req = SetParameters.Request()
        req.parameters = [Parameter(name="gain", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                                      double_value=2.5))]
        fut = cli.call_async(req)
        rclpy.spin_until_future_complete(client_node, fut, timeout_sec=10.0,
                                         executor=rclpy.executors.SingleThreadedExecutor(context=ctx))
        assert fut.done() and fut.result().results[0].successful
        assert node.get_parameter("gain").value == 2.5
    finally:
        rclpy.shutdown(context=ctx)
    assert errors == []


def test_an_incompatible_qos_event_reaches_its_handler(spun):
    from rclpy.event_handler import SubscriptionEventCallbacks
    node, errors = spun
    seen = []
    node.create_subscription(Int32, "/lean_test/qos", lambda m: None,
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE),
                             event_callbacks=SubscriptionEventCallbacks(incompatible_qos=seen.append))
    node.create_publisher(Int32, "/lean_test/qos", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    _until(lambda: seen, "the incompatible-QoS event", timeout=10.0 + EVENTS_PERIOD)
    assert errors == []


def test_a_coroutine_callback_is_an_error_naming_it():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("lean_executor_test_coroutine", context=ctx)

        async def cb():
            pass
        node.create_timer(0.01, cb)
        ex = LeanExecutor(context=ctx)
        ex.add_node(node)
        with pytest.raises(TypeError, match="coroutine"):
            for _ in range(100):
                ex.spin_once(timeout_sec=0.1)
        ex.shutdown()
    finally:
        rclpy.shutdown(context=ctx)


@pytest.mark.parametrize("kind", sorted(EXECUTORS))
def test_no_callback_runs_after_one_ended_the_context(kind):
    """sim_bridge ends a run by shutting its context down from a callback; the callbacks still
    ready in that wake-up must not run on the dead context (one publishing on it died of an
    RCLError before this was checked)."""
    from rclpy.executors import ExternalShutdownException
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node(f"lean_executor_test_end_{kind}", context=ctx)
    ran = []

    def cb(m):
        ran.append(m.data)
        rclpy.try_shutdown(context=ctx)
    node.create_subscription(Int32, "/lean_test/end", cb, RELIABLE)
    pub = node.create_publisher(Int32, "/lean_test/end", RELIABLE)
    _matched(pub)
    for i in range(3):                      # all three queued before the executor wakes
        pub.publish(Int32(data=i))
    time.sleep(0.2)
    ex = EXECUTORS[kind](context=ctx)
    ex.add_node(node)
    # rclpy's executor fails its next wait on the dead context (an RCLError creating its timeout
    # timer); LeanExecutor stops in the same wake-up, as rclpy's executor does at its next wait
    with pytest.raises(ExternalShutdownException if kind == "lean" else (ExternalShutdownException, RuntimeError)):
        for _ in range(20):
            ex.spin_once(timeout_sec=0.5)
    assert ran == [0]
