#!/usr/bin/env python
"""Benchmark of the SCARA-wall node tree (issue 7: arm_control + sim_bridge). Prints figures;
asserts nothing.

  1. real-time mode (params/arm_hybrid.yaml, ``mode: realtime``): the arm loop's achieved rate,
     lateness and execution time from /diagnostics (arm_control's ``tick``, sim_bridge's ``step``),
     and the 1 kHz on-time fraction seen by an observer: the share of sim states /arm/joint_states
     stamped t_k whose effort stamped t_k arrived before the state t_k + dt did;
  2. lockstep mode: sim steps per wall second (sim_bridge's summary line).

    . ./env.sh && python benchmarks/bench_arm_nodes.py [--seconds 5]
"""
from __future__ import annotations

import argparse
import os
import re
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test"))
os.environ.setdefault("GRASP_TEST_DOMAIN_ID", str(30 + os.getpid() % 30))
import ros_harness as H  # noqa: E402

PARAMS = REPO / "params" / "arm_hybrid.yaml"


def start(mode: str, seconds: float, logdir: Path):
    procs = {}
    for exe, name in (("arm_control", "arm_control"), ("sim_bridge", "sim_bridge")):
        extra = ["-p", f"mode:={mode}"] + (["-p", f"duration:={seconds}"] if name == "sim_bridge" else [])
        procs[name] = H.NodeProcess(exe, "--ros-args", "-r", f"__node:={name}", "--params-file", str(PARAMS),
                                    *extra, name=f"{name}_{mode}", log_dir=logdir)
    return procs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=5.0, help="sim seconds per run")
    a = ap.parse_args()
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    logdir = Path("/tmp/bench_arm_nodes")
    logdir.mkdir(exist_ok=True)
    obs = H.Observer("bench_arm_observer")
    be = QoSProfile(depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT)
    recv = {"js": {}, "eff": {}}

    def ns(m):
        return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec

    obs.node.create_subscription(JointState, "/arm/joint_states",
                                 lambda m: recv["js"].setdefault(ns(m), time.perf_counter()), be)
    obs.node.create_subscription(JointState, "/arm/effort_command",
                                 lambda m: recv["eff"].setdefault(ns(m), time.perf_counter()), be)
    obs.subscribe("/diagnostics", DiagnosticArray)

    # ---- real time
    procs = start("realtime", a.seconds, logdir)
    procs["sim_bridge"].wait(a.seconds + 90)
    out = procs["sim_bridge"].stdout().strip().splitlines()
    for p in procs.values():
        p.stop()
    print("[realtime] " + (out[-1] if out else "sim_bridge printed no summary"))
    last = {}
    for m in obs.messages("/diagnostics"):
        for s in m.status:
            if s.name in ("/arm_control", "/sim_bridge") and any(kv.key.endswith("achieved_rate_hz") for kv in s.values):
                last[s.name] = {kv.key: kv.value for kv in s.values}
    for name, loop in (("/arm_control", "tick"), ("/sim_bridge", "step")):
        kv = last.get(name, {})
        g = lambda k: float(kv.get(f"{loop}.{k}", "nan"))  # noqa: E731
        print(f"[realtime] {name:12s} {loop}: {g('achieved_rate_hz'):7.1f} Hz (nominal {g('nominal_rate_hz'):.0f}), "
              f"lateness mean {g('lateness_mean_ms'):.3f} ms max {g('lateness_max_ms'):.2f} ms, "
              f"missed {kv.get(loop + '.missed_deadlines', '?')}, exec mean {g('exec_time_mean_us'):.0f} µs "
              f"max {g('exec_time_max_us'):.0f} µs (last 1 s window)")
    js, eff = recv["js"], recv["eff"]
    dt = 1_000_000
    ks = sorted(k for k in js if k + dt in js)
    if ks:
        answered = np.array([k in eff for k in ks])
        on_time = np.array([k in eff and eff[k] < js[k + dt] for k in ks])
        lat = np.array([eff[k] - js[k] for k in ks if k in eff])
        print(f"[realtime] 1 kHz on-time fraction (effort t_k seen before state t_k+dt): {on_time.mean():.3f}; "
              f"answered at all: {answered.mean():.3f}; state→effort latency p50 {1e6 * np.median(lat):.0f} µs, "
              f"p99 {1e6 * np.percentile(lat, 99):.0f} µs (n = {len(ks)} states seen by the observer)")

    # ---- lockstep
    procs = start("lockstep", a.seconds, logdir)
    procs["sim_bridge"].wait(a.seconds * 20 + 120)
    out = procs["sim_bridge"].stdout()
    for p in procs.values():
        p.stop()
    m = re.search(r"steps_per_s=([0-9.]+)", out)
    print(f"[lockstep] {m.group(1) if m else '?'} sim steps per wall second ({a.seconds:g} s of sim time; "
          f"arm_control ticks every step)")
    print(f"[machine] {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    obs.close()


if __name__ == "__main__":
    main()
