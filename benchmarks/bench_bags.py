"""Benchmark of bag_record / bag_play on real processes.

    cd /work/main && . ./env.sh && python benchmarks/bench_bags.py [--seconds 5]

- Recorder: CPU (psutil, % of one core, over the recording) and dropped messages while two
  desired_trajectory publishers run at 500 Hz and 1 kHz. "sent" is derived from the
  publishers' own sequence numbers (stored by bag_record in the MCAP Message.sequence), read
  back from the bag with the mcap reader: sent = last - first + 1, dropped = sent - recorded.
- Player: p50 / p99 / max lateness of the publish calls behind the bag clock, as bag_play
  reports it, and the recorder's view of the replay (bytes equal, count).
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

ENV = {**os.environ, "ROS_DOMAIN_ID": str(150 + os.getpid() % 80), "ROS_LOCALHOST_ONLY": "1",
       "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1"}


def start(*cmd, out=None):
    return subprocess.Popen(list(cmd), env=ENV, stdout=out or subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            start_new_session=True)


def wait_for(path: Path, text: str, timeout=30.0):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if path.exists() and text in path.read_text(errors="replace"):
            return
        time.sleep(0.05)
    raise SystemExit(f"timed out waiting for {text!r} in {path}")


def stop(p, sig=signal.SIGINT, timeout=10):
    if p.poll() is None:
        os.killpg(p.pid, sig)
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def bag_stats(mcap_path):
    from mcap.reader import make_reader
    per = {}
    with open(mcap_path, "rb") as f:
        for _, ch, m in make_reader(f).iter_messages(log_time_order=False):
            per.setdefault(ch.topic, []).append(m.sequence)
    out = {}
    for t, seq in per.items():
        sent = max(seq) - min(seq) + 1
        out[t] = (len(seq), sent, sent - len(set(seq)))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=5.0)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_bags_"))
    pubs = [start("desired_trajectory", "--ros-args", "-p", "initial_position:=[0.0,0.1,0.0]", "-p", f"rate:={r}",
                  "-r", f"desired:=/bench/r{int(r)}") for r in (500.0, 1000.0)]
    log = tmp / "rec.log"
    with open(log, "w") as lf:
        rec = start("bag_record", "-o", str(tmp / "bench"), "/bench/r500", "/bench/r1000", out=lf)
        try:
            wait_for(log, "recording /bench/r500")
            wait_for(log, "recording /bench/r1000")
            proc = psutil.Process(rec.pid)
            proc.cpu_percent(None)
            cpu_t0 = sum(proc.cpu_times()[:2])
            t0 = time.monotonic()
            time.sleep(a.seconds)
            cpu = (sum(proc.cpu_times()[:2]) - cpu_t0) / (time.monotonic() - t0) * 100.0
        finally:
            stop(rec)
            for p in pubs:
                stop(p)
    print(f"recorder CPU while recording 500 Hz + 1 kHz: {cpu:.1f} % of one core ({a.seconds:.0f} s)")
    print(log.read_text().split("bag ", 1)[-1].strip().splitlines()[0])
    stats = bag_stats(tmp / "bench" / "bench_0.mcap")
    for t, (n, sent, dropped) in sorted(stats.items()):
        print(f"  {t:14s} recorded {n:6d}  sent (publisher sequence numbers) {sent:6d}  dropped {dropped}")

    # player timing (no recorder: the player's own lateness), then the recorder's view
    r = subprocess.run(["bag_play", str(tmp / "bench")], env=ENV, capture_output=True, text=True, timeout=120)
    print("bag_play alone:", r.stdout.strip().splitlines()[-1] if r.stdout.strip() else r.stderr[-500:])
    log2 = tmp / "rec2.log"
    with open(log2, "w") as lf:
        rec = start("bag_record", "-o", str(tmp / "replay"), "/bench/r500", "/bench/r1000", out=lf)
        play = start("bag_play", str(tmp / "bench"), "--start-paused", out=open(tmp / "play.log", "w"))
        try:
            wait_for(log2, "recording /bench/r500")
            wait_for(log2, "recording /bench/r1000")
            time.sleep(0.5)
            os.killpg(play.pid, signal.SIGUSR1)
            play.wait(120)
            time.sleep(0.5)
        finally:
            stop(play)
            stop(rec)
    print("bag_play while recorded:", (tmp / "play.log").read_text().strip().splitlines()[-1])
    s2 = bag_stats(tmp / "replay" / "replay_0.mcap")
    for t in sorted(stats):
        print(f"  replay {t:14s} recorded {s2.get(t, (0,))[0]:6d} of {stats[t][0]}")
    print(f"(bags in {tmp})")


if __name__ == "__main__":
    sys.exit(main())
