"""Cost of one executor wake-up: rclpy's SingleThreadedExecutor vs grasp_control's LeanExecutor,
measured in the same run on a node of a level node's size (four subscriptions, four publishers,
two timers, the parameter services and the QoS event handlers rclpy adds).

Run:  .venv/bin/python benchmarks/bench_executor.py [--n 3000]

Each iteration publishes one message to one of the node's subscriptions and calls
``spin_once``, which waits, takes it and runs the callback; the bare publish + take without an
executor is printed as the floor. Best of 5 interleaved repetitions.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))
os.environ.setdefault("GRASP_TEST_DOMAIN_ID", str(100 + os.getpid() % 30))
import ros_harness  # noqa: E402,F401  (an isolated ROS_DOMAIN_ID, localhost only)
from grasp_control.nodes.executor import LeanExecutor  # noqa: E402


def level_sized_node(ctx, name):
    node = rclpy.create_node(name, context=ctx)
    q = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    got = [0]
    pub = node.create_publisher(Float64, f"/{name}/in", q)
    sub = node.create_subscription(Float64, f"/{name}/in", lambda m: got.__setitem__(0, got[0] + 1), q)
    for i in range(3):
        node.create_subscription(Float64, f"/{name}/other{i}", lambda m: None, q)
        node.create_publisher(Float64, f"/{name}/out{i}", q)
    node.create_timer(0.1, lambda: None)
    node.create_timer(1.0, lambda: None)
    return node, pub, sub, got


def per_wakeup_us(ex, pub, got, n):
    msg = Float64(data=1.0)
    before = got[0]
    t0 = time.perf_counter()
    for _ in range(n):
        pub.publish(msg)
        ex.spin_once(timeout_sec=1.0)
    dt = (time.perf_counter() - t0) / n
    if got[0] - before < n * 0.99:
        raise SystemExit(f"bench_executor: {type(ex).__name__} delivered {got[0] - before} of {n} messages")
    return 1e6 * dt


def take_us(pub, sub, n):
    msg = Float64(data=1.0)
    t0 = time.perf_counter()
    for _ in range(n):
        pub.publish(msg)
        while sub.handle.take_message(sub.msg_type, sub.raw) is None:
            pass
    return 1e6 * (time.perf_counter() - t0) / n


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=3000, help="iterations per repetition")
    a = ap.parse_args()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    setups = {}
    for kind, cls in (("rclpy SingleThreadedExecutor", rclpy.executors.SingleThreadedExecutor),
                      ("LeanExecutor", LeanExecutor)):
        node, pub, sub, got = level_sized_node(ctx, "bench_executor_" + ("lean" if cls is LeanExecutor else "rclpy"))
        ex = cls(context=ctx)
        ex.add_node(node)
        setups[kind] = (ex, pub, sub, got)
    time.sleep(0.5)
    best = {k: math.inf for k in setups}
    for rep in range(5):
        for kind, (ex, pub, sub, got) in setups.items():
            best[kind] = min(best[kind], per_wakeup_us(ex, pub, got, a.n))
        print(f"  repetition {rep + 1}/5", file=sys.stderr, flush=True)
    ex, pub, sub, _ = setups["LeanExecutor"]
    ex.remove_node(next(iter(ex.get_nodes())))
    floor = min(take_us(pub, sub, a.n) for _ in range(5))
    r, lean = best["rclpy SingleThreadedExecutor"], best["LeanExecutor"]
    print(f"publish + spin_once of one ready subscription (best of 5 × {a.n}):")
    print(f"  rclpy SingleThreadedExecutor  {r:7.1f} µs")
    print(f"  LeanExecutor                  {lean:7.1f} µs   ({r / lean:.1f}× less)")
    print(f"  publish + take, no executor   {floor:7.1f} µs   (floor)")
    for ex, *_ in setups.values():
        ex.shutdown()
    rclpy.shutdown(context=ctx)


if __name__ == "__main__":
    main()
