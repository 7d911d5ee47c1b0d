#!/usr/bin/env python
"""Benchmark of the distributed hand tree (issue 5). Prints figures; asserts nothing.

Measured in the same run:
  1. the floor: bare rclpy round-trip latency between two processes (JointState, same QoS);
  2. real-time mode (Fig. 4.6 tree, 5 processes): sim-state-to-effort latency p50/p99 seen by one
     observer (receipt of /left/joint_states stamped t_k → receipt of /left/effort_command
     stamped t_k) and its ratio to the floor; achieved rate, lateness and execution time per
     level from /diagnostics; CPU per node (psutil);
  3. lockstep real-time factor (sim seconds per wall second);
  2 and 3 with the five processes separate, with sim_bridge + both PD levels in one process
  (sim_pd_fingers), with the feedforward level in that process too (sim_fingers) and with every
  level in it (sim_hand); 2 also with the real-time tree of params/hand_fig4_6_realtime.yaml. With the leaves in the bridge's process
  the state-to-effort latency is measured inside the bridge (push → torque back, whole run).
  Each real-time run also prints the box tracking error against ct_hand's desired trajectory
  (a tree whose levels are on time but lose the grasp is no success) and, per level, how old
  the parent's expected state was at its ticks, and, just before it, the machine's own floor for
  the on-time figure: a bare 1 kHz loop paced the same way at the same priority, in C
  (benchmarks/c/pacing_floor.c, if a C compiler exists) and in Python, idle and burning 0.5 ms
  of CPU per step (the stepping thread's mean work) — on this VM it misses ticks too, and the
  hypervisor's steal grows with the CPU the loop uses.

    . ./env.sh && python benchmarks/bench_tree_nodes.py [--seconds 10] [--configs ...]
        [--modes realtime lockstep] [--realtime-priority P ...]
"""
from __future__ import annotations

import argparse
import math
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
from grasp_control.timing import steal_seconds  # noqa: E402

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


PACING = textwrap.dedent("""
    import os, sys, time
    from grasp_control.timing import DeadlinePacer, LoopStats
    seconds, work, prio = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
    if prio:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
    stats, pacer = LoopStats(1e-3), DeadlinePacer(1e-3, time.perf_counter())
    end = time.perf_counter() + seconds
    while True:
        woke, _ = pacer.wait()
        if woke > end:
            break
        while time.perf_counter() < woke + work:    # the step's work, as busy CPU time
            pass
        stats.tick(woke, time.perf_counter())
    print(stats.ticks, stats.missed, pacer.overruns)
""")


def _c_floor_binary(logdir: Path) -> Path | None:
    """benchmarks/c/pacing_floor.c built with the system's C compiler (None if there is none)."""
    exe = logdir / "pacing_floor"
    src = REPO / "benchmarks" / "c" / "pacing_floor.c"
    if exe.exists() and exe.stat().st_mtime > src.stat().st_mtime:
        return exe
    for cc in ("cc", "gcc", "clang"):
        try:
            subprocess.run([cc, "-O2", "-o", str(exe), str(src)], check=True, capture_output=True)
            return exe
        except (OSError, subprocess.CalledProcessError):
            continue
    return None


def pacing_floor(seconds, work, prio, c_exe=None):
    """The machine's own floor for the on-time figure: a loop paced like the bridge's stepping
    thread (absolute 1 kHz deadlines, the same SCHED_FIFO priority, the same 1.5 T criterion)
    that does nothing but burn ``work`` seconds of CPU per step, alone, for ``seconds``: in Python
    (timing.DeadlinePacer) or, with ``c_exe``, the C loop of benchmarks/c/pacing_floor.c.
    Returns (on-time fraction, ticks, steal seconds during it)."""
    steal0 = steal_seconds()
    cmd = [str(c_exe)] if c_exe else [sys.executable, "-c", PACING]
    out = subprocess.run([*cmd, str(seconds), str(work), str(prio)], capture_output=True,
                         text=True, check=True).stdout.split()
    ticks, missed = int(out[0]), int(out[1])
    return 1.0 - missed / max(ticks, 1), ticks, steal_seconds() - steal0


SEPARATE = [("pd_finger", "pd_left"), ("pd_finger", "pd_right"), ("ff_fingers", "ff_fingers"),
            ("ct_hand", "ct_hand"), ("sim_bridge", "sim_bridge")]
COLOCATED = [("ff_fingers", "ff_fingers"), ("ct_hand", "ct_hand"), ("sim_pd_fingers", "sim_bridge")]
FINGERS = [("ct_hand", "ct_hand"), ("sim_fingers", "sim_bridge")]
HAND = [("sim_hand", "sim_bridge")]
#: configuration -> (params file, processes, label)
CONFIGS = {
    "separate": ("hand_fig4_6.yaml", SEPARATE, "5 processes"),
    "colocated": ("hand_fig4_6_colocated.yaml", COLOCATED, "bridge+PD in one process (sim_pd_fingers)"),
    "fingers": ("hand_fig4_6_one_process_fingers.yaml", FINGERS, "bridge+PD+ff in one process (sim_fingers)"),
    "hand": ("hand_fig4_6_one_process.yaml", HAND, "every level in one process (sim_hand)"),
    "realtime": ("hand_fig4_6_realtime.yaml", COLOCATED, "real-time tree (params/hand_fig4_6_realtime.yaml: "
                 "sim_pd_fingers, SCHED_FIFO 50/40/30, ff 200 Hz, ct Kp 100)"),
}
LOCKSTEP_CONFIGS = ("separate", "colocated", "fingers", "hand")   # the real-time tree's changes are for real time


def start_tree(mode, duration, logdir, config="separate", bridge_args=(), level_args=()):
    procs = {}
    params = REPO / "params" / CONFIGS[config][0]
    for exe, name in CONFIGS[config][1]:
        extra = ["-p", f"mode:={mode}"]
        if name == "sim_bridge":
            extra += ["-p", f"duration:={duration}", *bridge_args]
        else:
            extra += list(level_args)
        procs[name] = H.NodeProcess(exe, "--ros-args", "-r", f"__node:={name}", "--params-file",
                                    str(params), *extra, name=name, log_dir=logdir)
    return procs


def _loops(msgs, t_from):
    """Per (node, loop): ticks and missed deadlines summed over the /diagnostics windows after
    the warm-up, and the last report's figures."""
    from grasp_control.tools.bringup import add_tick_counts
    counts, last = {}, {}
    for m in msgs:
        t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        for st in m.status:
            kv = {x.key: x.value for x in st.values}
            last[st.name] = kv
            if t >= t_from:
                add_tick_counts(counts.setdefault(st.name, {}), kv)
    return {(name, loop): c for name, r in counts.items() for loop, c in r.items()}, last


def realtime_run(obs, seconds, logdir, floor50, floor99, config, priority=None, level_priority=None):
    import psutil
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    tag = "realtime, " + CONFIGS[config][2] + ("" if priority is None else f", realtime_priority {priority}") \
        + ("" if level_priority is None else f", levels' realtime_priority {level_priority}")
    if level_priority is None and priority == 0:
        level_priority = 0
    colocated = config != "separate"
    be = QoSProfile(depth=2000, reliability=ReliabilityPolicy.BEST_EFFORT)
    recv = {"js": {}, "eff": {}}

    def on_js(m):
        recv["js"].setdefault(round(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, 6), time.perf_counter())

    def on_eff(m):
        recv["eff"].setdefault(round(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, 6), time.perf_counter())
    subs = [obs.node.create_subscription(JointState, "/left/joint_states", on_js, be),
            obs.node.create_subscription(JointState, "/left/effort_command", on_eff, be)]
    from geometry_msgs.msg import PoseStamped
    from grasp_control_msgs.msg import ExpectedState
    obs.subscribe("/diagnostics", DiagnosticArray)
    obs.subscribe("/sim/object_pose", PoseStamped)
    obs.subscribe("/ct_hand/desired", ExpectedState)
    for topic in ("/diagnostics", "/sim/object_pose", "/ct_hand/desired"):
        obs.clear(topic)
    # the machine's floor just before the tree: the same pacing with no work, and with the
    # stepping thread's mean work (~0.5 ms per step), at the bridge's priority
    floor_prio = priority if priority is not None else (50 if config == "realtime" else 0)
    c_exe = _c_floor_binary(logdir)
    if c_exe is None:
        print(f"[{tag}] floor: no C compiler (cc, gcc, clang) here, so only the Python floor")
    for lang, exe in (("C", c_exe), ("Python", None)):
        if lang == "C" and exe is None:
            continue
        for work in (0.0, 0.5e-3):
            on, ticks, st = pacing_floor(min(seconds, 8.0), work, floor_prio, exe)
            print(f"[{tag}] floor: a bare 1 kHz loop in {lang} (SCHED_FIFO {floor_prio}, {1e3 * work:.1f} ms of busy "
                  f"CPU per step) on time {100 * on:.2f} % of {ticks} ticks; steal {st:.2f} s")
    # priority 0 (unless level_priority says otherwise): ordinary scheduling for every process
    procs = start_tree("realtime", seconds, logdir, config,
                       # the executor thread below the stepping thread (0 with it: ordinary scheduling)
                       bridge_args=() if priority is None else ["-p", f"realtime_priority:={priority}", "-p",
                                                                f"executor_priority:={max(0, min(45, priority - 1))}"],
                       level_args=() if level_priority is None else ["-p", f"realtime_priority:={level_priority}"])
    ps = {n: psutil.Process(p.pid) for n, p in procs.items()}
    time.sleep(6.0)

    def cpu_s():
        out = {}
        for n, p in ps.items():
            try:
                c = p.cpu_times()
                out[n] = c.user + c.system
            except psutil.NoSuchProcess:
                pass
        return out
    t_cpu, cpu0 = time.time(), cpu_s()
    t_warm = t_cpu                        # /diagnostics stamps are wall time; skip the start-up windows
    steal0 = steal_seconds()
    # CPU per process: sampled while the bridge runs (it exits at the end of the duration)
    t_last, cpu_last = t_cpu, cpu0
    t_end = time.monotonic() + seconds + 90
    while procs["sim_bridge"].alive() and time.monotonic() < t_end:
        c = cpu_s()
        if procs["sim_bridge"].alive() and len(c) == len(cpu0):
            t_last, cpu_last = time.time(), c
        time.sleep(0.25)
    procs["sim_bridge"].wait(30)
    steal = steal_seconds() - steal0
    dt_cpu = max(t_last - t_cpu, 1e-9)
    cpu = {n: 100.0 * (cpu_last[n] - cpu0[n]) / dt_cpu for n in cpu0}
    tot, last = _loops(obs.messages("/diagnostics"), t_warm)
    if colocated:
        kv = last.get("/sim_bridge", {})
        if "hosted_leaf_latency_p50_us" in kv:
            p50, p99 = 1e-6 * float(kv["hosted_leaf_latency_p50_us"]), 1e-6 * float(kv["hosted_leaf_latency_p99_us"])
            print(f"[{tag}] sim state → effort latency (function calls to the PD level): p50 {1e6 * p50:.0f} µs, "
                  f"p99 {1e6 * p99:.0f} µs (n={kv['hosted_leaf_latency_n']}); ratio to the floor round trip: "
                  f"p50 {p50 / floor50:.2f}, p99 {p99 / floor99:.2f}")
    else:
        lat = np.array([recv["eff"][t] - recv["js"][t] for t in recv["eff"] if t in recv["js"]])
        lat = lat[lat > 0]
        if lat.size:
            p50, p99 = np.percentile(lat, 50), np.percentile(lat, 99)
            print(f"[{tag}] sim state → effort latency (PD node in between): p50 {1e6 * p50:.0f} µs, p99 "
                  f"{1e6 * p99:.0f} µs (n={lat.size}); ratio to the floor round trip: p50 {p50 / floor50:.2f}, "
                  f"p99 {p99 / floor99:.2f}")
    for name in ("/sim_bridge", "/pd_left", "/pd_right", "/ff_fingers", "/ct_hand"):
        kv = last.get(name, {})
        for (n, base), (ticks, missed) in sorted(tot.items()):
            if n != name:
                continue
            on_time = 1.0 - missed / ticks if ticks else float("nan")
            print(f"[{tag}] {name:12s} {base}: {float(kv.get(base + '.achieved_rate_hz', 'nan')):7.1f} Hz (nominal "
                  f"{float(kv.get(base + '.nominal_rate_hz', 'nan')):.0f}), on time (period ≤ 1.5 T) "
                  f"{100 * on_time:.2f} % of {ticks:.0f} ticks, lateness mean {float(kv.get(base + '.lateness_mean_ms', 'nan')):.3f} ms, "
                  f"exec mean {float(kv.get(base + '.exec_time_mean_us', 'nan')):.0f} µs"
                  + (f", parent's expected state {float(kv['parent_age_mean_ms']):.1f} ms old on average (max "
                     f"{float(kv['parent_age_max_ms']):.1f})" if "parent_age_mean_ms" in kv else ""))
    kv = last.get("/sim_bridge", {})
    if "gc_passes" in kv:
        print(f"[{tag}] garbage collection in the stepping thread (automatic collector off): {kv['gc_passes']} "
              f"passes, mean {float(kv['gc_pass_mean_us']):.0f} µs, max {float(kv['gc_pass_max_us']):.0f} µs, "
              f"{kv['gc_collected']} objects collected")
    err = _tracking(obs)
    if err:
        print(f"[{tag}] box tracking vs ct_hand's desired: max {1e3 * err['position_error_max_m']:.2f} mm, "
              f"angle max {math.degrees(err['angle_error_max_rad']):.2f}° ({err['samples']} poses)"
              + ("  ← the grasp was lost" if err["position_error_max_m"] > 5e-3 else ""))
    if steal == steal:
        print(f"[{tag}] CPU time the hypervisor took from this VM during the run (steal, /proc/stat): "
              f"{steal:.2f} s over {dt_cpu:.1f} s")
    for n, c in cpu.items():
        print(f"[{tag}] CPU {n:12s} {c:5.1f} % of a core (over {dt_cpu:.1f} s)")
    for p in procs.values():
        p.stop()
    for sub in subs:
        obs.node.destroy_subscription(sub)


def _tracking(obs) -> dict:
    from grasp_control.tools.bringup import tracking_errors

    def t(h):
        return h.stamp.sec + 1e-9 * h.stamp.nanosec
    poses = [(t(m.header), m.pose.position.x, m.pose.position.y,
              2.0 * math.atan2(m.pose.orientation.z, m.pose.orientation.w)) for m in obs.messages("/sim/object_pose")]
    ref = [(t(m.header), *m.position) for m in obs.messages("/ct_hand/desired") if len(m.position) == 3]
    return tracking_errors(poses, ref) if poses and ref else {}


def lockstep_rtf(obs, seconds, logdir, config):
    obs.clear("/sim/object_pose")
    procs = start_tree("lockstep", seconds, logdir, config)
    steal0 = steal_seconds()
    t0 = None
    while procs["sim_bridge"].alive():
        ms = obs.messages("/sim/object_pose")
        if t0 is None and ms:
            t0 = (time.perf_counter(), ms[-1].header.stamp.sec + 1e-9 * ms[-1].header.stamp.nanosec)
        time.sleep(0.05)
    ms = obs.messages("/sim/object_pose")
    t1 = (time.perf_counter(), ms[-1].header.stamp.sec + 1e-9 * ms[-1].header.stamp.nanosec)
    steal = steal_seconds() - steal0
    for p in procs.values():
        p.stop()
    return (t1[1] - t0[1]) / (t1[0] - t0[0]), t1[1] - t0[1], t1[0] - t0[0], steal


HOSTS = {"sim_pd_fingers": ("pd",), "sim_fingers": ("pd", "ff"), "sim_hand": ("pd", "ff", "ct")}


def lockstep_bound(config, floor50):
    """The lockstep real-time factor that the process boundaries alone allow: in lockstep the
    round trips of a tick are in series (simulator → PD → (ff → ct → ff) → PD → simulator), and
    each edge between processes costs at least the floor's round trip; per sim second that is
    Σ (rate of each edge that crosses a process), so RTF ≤ 1 / (Σ rates × floor p50). None
    when no lockstep edge crosses a process."""
    import yaml
    doc = yaml.safe_load((REPO / "params" / CONFIGS[config][0]).read_text())
    rate = {lvl: doc[node]["ros__parameters"]["rate"] for lvl, node in (("pd", "pd_left"), ("ff", "ff_fingers"),
                                                                         ("ct", "ct_hand"))}
    in_sim = {lvl for exe, _ in CONFIGS[config][1] for lvl in HOSTS.get(exe, ())}
    # edge (child, parent) and the rate of its round trips
    edges = [("sim", "pd", rate["pd"]), ("pd", "ff", rate["ff"]), ("ff", "ct", rate["ct"])]
    proc = {lvl: "sim" if lvl in in_sim else lvl for lvl in ("pd", "ff", "ct")} | {"sim": "sim"}
    crossing = sum(r for a, b, r in edges if proc[a] != proc[b])
    return 1.0 / (crossing * floor50) if crossing else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0, help="sim seconds per tree run")
    ap.add_argument("--configs", nargs="+", choices=tuple(CONFIGS), default=None,
                    help="tree configurations to run (default: all in real time, all but 'realtime' in lockstep)")
    ap.add_argument("--modes", nargs="+", choices=("realtime", "lockstep"), default=["realtime", "lockstep"],
                    help="modes to run (default: both)")
    ap.add_argument("--realtime-priority", type=int, nargs="+", default=[None], metavar="P",
                    help="realtime runs: override the bridge's realtime_priority (SCHED_FIFO of its stepping "
                         "thread; 0 = ordinary scheduling, for the levels too); several values = one run each "
                         "(default: the params file's)")
    ap.add_argument("--level-priority", type=int, nargs="+", default=[None], metavar="P",
                    help="realtime runs: override the realtime_priority of the levels in their own processes "
                         "(ff_fingers, ct_hand: SCHED_FIFO of their executor threads; 0 = ordinary); several "
                         "values = one run each, for each --realtime-priority (default: the params file's)")
    a = ap.parse_args()
    from geometry_msgs.msg import PoseStamped
    logdir = Path("/tmp/bench_tree_nodes")
    logdir.mkdir(exist_ok=True)
    obs = H.Observer("bench_observer")
    rt = floor_latency(obs)
    floor50, floor99 = np.percentile(rt, 50), np.percentile(rt, 99)
    print(f"[floor] rclpy round trip between two processes (reliable, depth 10): p50 {1e6 * floor50:.0f} µs, "
          f"p99 {1e6 * floor99:.0f} µs, n={rt.size}")
    obs.subscribe("/sim/object_pose", PoseStamped)
    for config in (a.configs or CONFIGS) if "realtime" in a.modes else ():
        for prio in a.realtime_priority:
            for lprio in a.level_priority:
                realtime_run(obs, a.seconds, logdir, floor50, floor99, config, prio, lprio)
    for config in (a.configs or LOCKSTEP_CONFIGS) if "lockstep" in a.modes else ():
        rtf, sim, wall, steal = lockstep_rtf(obs, a.seconds, logdir, config)
        bound = lockstep_bound(config, floor50)
        print(f"[lockstep] real-time factor, {CONFIGS[config][2]}: {rtf:.3f} ({sim:.2f} sim s in {wall:.1f} wall s; "
              f"hypervisor steal {steal:.2f} s); the floor's round trips alone allow "
              + (f"{bound:.2f}" if bound else "any (no lockstep edge crosses a process)"))
    obs.close()


if __name__ == "__main__":
    main()
