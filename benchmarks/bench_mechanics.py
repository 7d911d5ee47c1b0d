"""Per-call cost of the mechanics layer vs the bare Pinocchio calls it wraps.

Run:  .venv/bin/python benchmarks/bench_mechanics.py [--n 20000]

Prints µs per call (best of 5 repetitions of n calls, time.perf_counter) and, for each
OpenChain method, the ratio to the bare Pinocchio call measured in the same run. Extend by
adding ``bench(name, fn, n)`` lines (e.g. for G and M̃)."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from grasp_control.mechanics.dynamics import OpenChain  # noqa: E402
XML = ROOT / "test" / "data" / "two_link_finger.xml"
CHAINS = {"finger (2 DOF)": ("f_link1", "f_tip_site"), "scara (4 DOF)": ("s_link1", "s_tool")}


def bench(name: str, fn, n: int, repeat: int = 5) -> float:
    """Best-of-``repeat`` µs per call of ``fn()`` over ``n`` calls; prints and returns it."""
    fn()  # warm-up
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    us = best * 1e6
    print(f"  {name:<34s} {us:8.2f} µs")
    return us


def main(n: int) -> None:
    for title, (root, tip) in CHAINS.items():
        ch = OpenChain.from_mjcf(XML, root, tip)
        model, data = ch.model, ch.model.createData()
        fid = model.getFrameId(ch.tip_frame)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        rng = np.random.default_rng(0)
        q, v = rng.uniform(-1, 1, ch.nq), rng.normal(size=ch.nv)
        p = ch.fk(q)[:3, 3] + 0.01
        print(f"{title}")
        pairs = [
            ("M", lambda: ch.M(q), lambda: pin.crba(model, data, q)),
            ("C", lambda: ch.C(q, v), lambda: pin.computeCoriolisMatrix(model, data, q, v)),
            ("N", lambda: ch.N(q, v), lambda: pin.computeGeneralizedGravity(model, data, q)),
            ("jacobian", lambda: ch.jacobian(q),
             lambda: pin.computeFrameJacobian(model, data, q, fid, lwa)),
            ("jacobian(point)", lambda: ch.jacobian(q, point=p),
             lambda: pin.computeFrameJacobian(model, data, q, fid, lwa)),
            ("jacobian_dot", lambda: ch.jacobian_dot(q, v),
             lambda: (pin.computeJointJacobiansTimeVariation(model, data, q, v),
                      pin.updateFramePlacement(model, data, fid),
                      pin.getFrameJacobianTimeVariation(model, data, fid, lwa))),
        ]
        for name, wrapped, bare in pairs:
            t_w = bench(f"OpenChain.{name}", wrapped, n)
            t_b = bench(f"pinocchio ({name})", bare, n)
            print(f"  {'ratio':<34s} {t_w / t_b:8.2f} ×")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="calls per repetition")
    main(ap.parse_args().n)
