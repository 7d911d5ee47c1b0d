#!/usr/bin/env python
"""Benchmark of the distributed hand tree (issue 5). Prints figures; asserts nothing.

Measured in the same run:
  1. the floor: bare rclpy round-trip latency between two processes (JointState, same QoS);
  2. real-time mode (Fig. 4.6 tree, 5 processes): sim-state-to-effort latency p50/p99 seen by one
     observer (receipt of /left/joint_states stamped t_k → receipt of /left/effort_command
     stamped t_k) and its ratio to the floor; achieved rate, lateness and execution time per
     level from /diagnostics; CPU per node (psutil);
  3. lockstep real-time factor (sim seconds per wall second), processes separate.

    . ./env.sh && python benchmarks/bench_tree_nodes.py [--seconds 10]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test"))
os.environ.setdefault("GRASP_TEST_DOMAIN_ID", str(60 + os.getpid() % 30))
import ros_harness as H  # noqa: E402

PING = textwrap.dedent("""
    import sys, rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    rclpy.init()
    n = rclpy.create_node("bench_echo")
    q = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = n.create_publisher(JointState, "/bench/pong", q)
    n.create_subscription(JointState, "/bench/ping", lambda m: pub.publish(m), q)
    rclpy.spin(n)
""")


def floor_latency(obs, n=2000):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    p = subprocess.Popen([sys.executable, "-c", PING], env={**os.environ, **H.ROS_ENV}, preexec_fn=H._child_setup)
    q = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    obs.subscribe("/bench/pong", JointState, qos=q)
    pub = obs.publisher("/bench/ping", JointState, q)
    obs.wait_for(lambda: obs.node.count_subscribers("/bench/ping") > 0 and obs.node.count_publishers("/bench/pong") > 0, 30, "echo")
    time.sleep(1.0)
    rtts = []
    for i in range(n):
        k = len(obs.messages("/bench/pong"))
        m = JointState(name=["a", "b", "c"], position=[1.0, 2.0, 3.0], velocity=[0.0, 0.0, float(i)])
        t0 = time.perf_counter()
        pub.publish(m)
        while len(obs.messages("/bench/pong")) == k:
            if time.perf_counter() - t0 > 1.0:
                break
            time.sleep(0)
        rtts.append(time.perf_counter() - t0)
    p.kill()
    return np.array(rtts)


def start_tree(mode, duration, logdir):
    procs = {}
    for exe, name in [("pd_finger", "pd_left"), ("pd_finger", "pd_right"), ("ff_fingers", "ff_fingers"),
                      ("ct_hand", "ct_hand"), ("sim_bridge", "sim_bridge")]:
        extra = ["-p", f"mode:={mode}"] + (["-p", f"duration:={duration}"] if name == "sim_bridge" else [])
        procs[name] = H.NodeProcess(exe, "--ros-args", "-r", f"__node:={name}", "--params-file",
                                    str(REPO / "params" / "hand_fig4_6.yaml"), *extra, name=name, log_dir=logdir)
    return procs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0, help="sim seconds per tree run")
    a = ap.parse_args()
    import psutil
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    logdir = Path("/tmp/bench_tree_nodes")
    logdir.mkdir(exist_ok=True)
    obs = H.Observer("bench_observer")
    rt = floor_latency(obs)
    floor50, floor99 = np.percentile(rt, 50), np.percentile(rt, 99)
    print(f"[floor] rclpy round trip between two processes (reliable, depth 10): p50 {1e6 * floor50:.0f} µs, "
          f"p99 {1e6 * floor99:.0f} µs, n={rt.size}")

    # ---- real time
    be = QoSProfile(depth=2000, reliability=ReliabilityPolicy.BEST_EFFORT)
    recv = {"js": {}, "eff": {}}

    def on_js(m):
        recv["js"].setdefault(round(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, 6), time.perf_counter())

    def on_eff(m):
        recv["eff"].setdefault(round(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, 6), time.perf_counter())
    obs.node.create_subscription(JointState, "/left/joint_states", on_js, be)
    obs.node.create_subscription(JointState, "/left/effort_command", on_eff, be)
    obs.subscribe("/diagnostics", DiagnosticArray)
    obs.subscribe("/sim/object_pose", PoseStamped)
    procs = start_tree("realtime", a.seconds, logdir)
    ps = {n: psutil.Process(p.pid) for n, p in procs.items()}
    time.sleep(6.0)
    for p in ps.values():
        p.cpu_percent(None)
    t_cpu = time.time()
    procs["sim_bridge"].wait(a.seconds + 60)
    cpu = {}
    for n, p in ps.items():
        try:
            cpu[n] = p.cpu_percent(None)
        except psutil.NoSuchProcess:
            cpu[n] = float("nan")
    dt_cpu = time.time() - t_cpu
    lat = np.array([recv["eff"][t] - recv["js"][t] for t in recv["eff"] if t in recv["js"]])
    lat = lat[lat > 0]
    if lat.size:
        p50, p99 = np.percentile(lat, 50), np.percentile(lat, 99)
        print(f"[realtime] sim state → effort latency (PD node in between): p50 {1e6 * p50:.0f} µs, p99 {1e6 * p99:.0f} µs "
              f"(n={lat.size}); ratio to the floor round trip: p50 {p50 / floor50:.2f}, p99 {p99 / floor99:.2f}")
    last = {}
    for m in obs.messages("/diagnostics"):
        for s in m.status:
            last[s.name] = {kv.key: kv.value for kv in s.values}
    for name in ("/sim_bridge", "/pd_left", "/pd_right", "/ff_fingers", "/ct_hand"):
        kv = last.get(name, {})
        keys = [k for k in kv if k.endswith("achieved_rate_hz")]
        for k in keys:
            base = k.rsplit(".", 1)[0]
            print(f"[realtime] {name:12s} {base}: {float(kv[k]):7.1f} Hz (nominal {float(kv.get(base + '.nominal_rate_hz', 'nan')):.0f}), "
                  f"lateness mean {float(kv.get(base + '.lateness_mean_ms', 'nan')):.3f} ms max {float(kv.get(base + '.lateness_max_ms', 'nan')):.2f} ms, "
                  f"missed {kv.get(base + '.missed_deadlines', '?')}, exec mean {float(kv.get(base + '.exec_time_mean_us', 'nan')):.0f} µs")
        for k in ("on_time_fraction", "steps_on_time_fraction", "real_time_factor"):
            if k in kv:
                print(f"[realtime] {name:12s} {k}: {kv[k]}")
    for n, c in cpu.items():
        print(f"[realtime] CPU {n:12s} {c:5.1f} % of a core (over {dt_cpu:.1f} s)")
    for p in procs.values():
        p.stop()

    # ---- lockstep
    obs.clear("/sim/object_pose")
    procs = start_tree("lockstep", a.seconds, logdir)
    t0 = None
    while procs["sim_bridge"].alive():
        ms = obs.messages("/sim/object_pose")
        if t0 is None and ms:
            t0 = (time.perf_counter(), ms[-1].header.stamp.sec + 1e-9 * ms[-1].header.stamp.nanosec)
        time.sleep(0.05)
    ms = obs.messages("/sim/object_pose")
    t1 = (time.perf_counter(), ms[-1].header.stamp.sec + 1e-9 * ms[-1].header.stamp.nanosec)
    rtf = (t1[1] - t0[1]) / (t1[0] - t0[0])
    print(f"[lockstep] real-time factor with 5 separate processes: {rtf:.3f} "
          f"({t1[1] - t0[1]:.2f} sim s in {t1[0] - t0[0]:.1f} wall s)")
    for p in procs.values():
        p.stop()
    obs.close()


if __name__ == "__main__":
    main()
