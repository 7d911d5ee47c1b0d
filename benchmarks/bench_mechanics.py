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


def planar_hand(n: int) -> None:
    """The planar two-fingered hand of Fig. 4.5: M, C, N, J of the fingers, the grasp map G
    (eq. 2.6) and the composed M̃ = M_b + 𝒜ᵀM_f𝒜 (eqs. 3.8, 4.4), against the bare Pinocchio
    calls they make (crba, Coriolis, gravity, frame Jacobian of both fingers)."""
    from grasp_control.hand.model import PlanarHand
    from grasp_control.hand.tree import grasp_map_points
    from grasp_control.mechanics.constrained import block_diag_dynamics, constrained_dynamics
    from grasp_control.mechanics.contact import grasp_map
    hand = PlanarHand.from_mjcf()
    th, xb = hand.grasp_keyframe()
    thd = np.array([0.1, -0.2, 0.05, 0.3])
    xf = hand.f(th)
    from grasp_control.mechanics.contact import Contact
    contacts = [Contact("point_friction", np.r_[xf[2 * i:2 * i + 2] - xb[:2], 0.0],
                        np.r_[(-1.0, 1.0)[i], 0.0, 0.0], mu=hand.mu[("left", "right")[i]]) for i in range(2)]
    chains = [hand._finger(s, "bench")[1] for s in ("left", "right")]
    bare = [(F.chain.model, F.chain.model.createData(), F.chain.model.getFrameId(F.tip)) for F in chains]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    q2 = [th[:2], th[2:]]
    v2 = [thd[:2], thd[2:]]

    def Mt():
        Mf, Cf, Nf = block_diag_dynamics([(hand.M_finger(s, q), hand.C_finger(s, q, v), hand.N_finger(s, q))
                                          for s, q, v in zip(("left", "right"), q2, v2)])
        return constrained_dynamics(hand.M_b(), hand.C_b(), hand.N_b(), Mf, Cf, Nf, hand.J(th),
                                    grasp_map_points(xf, xb), hand.Jdot(th, thd), np.zeros((3, 4))).M

    def bare_all():
        for (m, d, fid), q, v in zip(bare, q2, v2):
            pin.crba(m, d, q)
            pin.computeCoriolisMatrix(m, d, q, v)
            pin.computeGeneralizedGravity(m, d, q)
            pin.computeFrameJacobian(m, d, q, fid, lwa)
            pin.computeJointJacobiansTimeVariation(m, d, q, v)
            pin.getFrameJacobianTimeVariation(m, d, fid, lwa)
    print("planar two-fingered hand (Fig. 4.5, read from sim_bridge/models/planar_hand.xml)")
    bench("M_finger (left)", lambda: hand.M_finger("left", q2[0]), n)
    bench("C_finger (left)", lambda: hand.C_finger("left", q2[0], v2[0]), n)
    bench("N_finger (left)", lambda: hand.N_finger("left", q2[0]), n)
    bench("J (4×4, both fingers, contact point)", lambda: hand.J(th), n)
    bench("G: contact.grasp_map (eq. 2.6)", lambda: grasp_map(contacts, planar=True, frame="object"), n // 10)
    bench("G: hand.tree.grasp_map_points", lambda: grasp_map_points(xf, xb), n)
    t_mt = bench("M̃ composed (M, C, N, J, J̇ of both fingers)", Mt, n // 10)
    t_b = bench("bare pinocchio calls M̃ makes", bare_all, n // 10)
    print(f"  {'ratio M̃ / bare pinocchio':<34s} {t_mt / t_b:8.2f} ×")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="calls per repetition")
    a = ap.parse_args()
    main(a.n)
    planar_hand(a.n)
