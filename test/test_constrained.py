"""Tests of grasp_control.mechanics.constrained (thesis §3.3, eqs. 3.4–3.10, ch. 4 eqs. 4.2–4.13).

Oracles: Pinocchio (finger M, C, N, J, J̇, ABA, potential energy), an inverse-kinematics solve
of the holonomic grasp constraint (finite differences along a constraint-consistent motion),
the full Lagrange-multiplier (KKT) system of eqs. 3.4–3.6, energy conservation of an
integrated trajectory, Khatib's operational-space inertia (J M⁻¹ Jᵀ)⁻¹ and the closed forms of
eq. 2.6.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg as sla
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import root

from grasp_control.errors import DimensionError, SingularityError
from grasp_control.mechanics.constrained import (
    align_rows, block_diag_dynamics, cartesian_dynamics, constrained_dynamics,
    internal_force_basis, joint_torques, object_force, split_forces, surface_following_dynamics)

GRAV = 9.81
SETTINGS = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
seeds = st.integers(0, 2**32 - 1)


def convention_ok(row):
    """Documented sign rule: the largest-magnitude entry is positive; among entries tied within
    1e-9 relative, the lowest index decides."""
    a = np.abs(row)
    return row[np.flatnonzero(a >= a.max() * (1 - 1e-9))[0]] > 0


# ----------------------------------------------------------------------------- test fixtures
def add_finger(model, base_x, l1, l2, m1, m2, name):
    """A planar 2-link finger (revolute z joints) with base at (base_x, 0) and a tip frame."""
    def rod(m, l):
        return pin.Inertia(m, np.array([l / 2, 0, 0]), np.diag([1e-6, m * l**2 / 12, m * l**2 / 12]))
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([base_x, 0, 0])),
                        f"{name}_j1")
    model.appendBodyToJoint(j1, rod(m1, l1), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([l1, 0, 0])),
                        f"{name}_j2")
    model.appendBodyToJoint(j2, rod(m2, l2), pin.SE3.Identity())
    model.addFrame(pin.Frame(f"{name}_tip", j2, 0, pin.SE3(np.eye(3), np.array([l2, 0, 0])),
                             pin.FrameType.OP_FRAME))


def new_model():
    model = pin.Model()
    model.gravity.linear = np.array([0.0, -GRAV, 0.0])
    return model


class Fingers:
    """Pinocchio oracle for a set of planar 2-link fingers (one model, one branch each)."""

    def __init__(self, specs):
        self.model = new_model()
        for s in specs:
            add_finger(self.model, *s)
        self.data = self.model.createData()
        self.tips = [self.model.getFrameId(f"{s[-1]}_tip") for s in specs]

    def terms(self, q, v):
        m, d = self.model, self.data
        M = pin.crba(m, d, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(m, d, q, v).copy()
        N = pin.computeGeneralizedGravity(m, d, q).copy()
        return M, C, N

    def tip_positions(self, q):
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.concatenate([self.data.oMf[f].translation[:2] for f in self.tips])

    def jac(self, q, v):
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        pin.computeJointJacobiansTimeVariation(m, d, q, v)
        pin.updateFramePlacements(m, d)
        LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J = np.vstack([pin.getFrameJacobian(m, d, f, LWA)[:2] for f in self.tips])
        Jd = np.vstack([pin.getFrameJacobianTimeVariation(m, d, f, LWA)[:2] for f in self.tips])
        return J, Jd

    def potential(self, q):
        return pin.computePotentialEnergy(self.model, self.data, q)


def rot(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


class Box:
    """Planar box x = (x_b, y_b, φ), fixed contact points r_i (box frame) — fixed contact model.

    Holonomic constraint h(θ, x) = tip_i(θ) − (p_b + R(φ) r_i) = 0, so J = ∂tip/∂θ and
    Gᵀ = ∂(p_b + R r_i)/∂x are consistent by construction."""

    def __init__(self, m, I, offsets):
        self.m, self.I, self.r = m, I, [np.asarray(r, float) for r in offsets]
        self.M = np.diag([m, m, I])
        self.C = np.zeros((3, 3))
        self.N = np.array([0.0, m * GRAV, 0.0])

    def contacts(self, x):
        return np.concatenate([x[:2] + rot(x[2]) @ r for r in self.r])

    def G(self, x):
        cols = []
        for r in self.r:
            w = rot(x[2]) @ r
            cols.append(np.array([[1, 0], [0, 1], [-w[1], w[0]]]))
        return np.hstack(cols)

    def Gdot(self, x, xd):
        cols = []
        for r in self.r:
            w = rot(x[2]) @ r
            cols.append(xd[2] * np.array([[0, 0], [0, 0], [-w[0], -w[1]]]))
        return np.hstack(cols)


def random_hand(seed, antipodal=False):
    """Two random fingers, a random consistent grasp (θ, x) and the box through the tips."""
    rng = np.random.default_rng(seed)
    specs = [(-0.06, *rng.uniform(0.06, 0.14, 2), *rng.uniform(0.05, 0.5, 2), "left"),
             (+0.06, *rng.uniform(0.06, 0.14, 2), *rng.uniform(0.05, 0.5, 2), "right")]
    fingers = Fingers(specs)
    q = np.array([rng.uniform(0.6, 2.2), rng.choice([-1, 1]) * rng.uniform(0.4, 2.4),
                  rng.uniform(0.9, 2.5), rng.choice([-1, 1]) * rng.uniform(0.4, 2.4)])
    p = fingers.tip_positions(q)
    pL, pR = p[:2], p[2:]
    if antipodal:
        d = pR - pL
        phi = np.arctan2(d[1], d[0])
        x = np.array([*(pL + pR) / 2, phi])
        r = np.linalg.norm(d) / 2
        offsets = [(-r, 0.0), (r, 0.0)]
    else:
        x = np.array([*((pL + pR) / 2 + rng.uniform(-0.02, 0.02, 2)), rng.uniform(-np.pi, np.pi)])
        offsets = [rot(x[2]).T @ (pi - x[:2]) for pi in (pL, pR)]
    box = Box(rng.uniform(0.05, 1.0), rng.uniform(1e-4, 5e-3), offsets)
    return rng, fingers, box, q, x


def well_posed(fingers, box, q, x):
    J, _ = fingers.jac(q, np.zeros(4))
    G = box.G(x)
    return (np.linalg.cond(J) < 1e3 and np.linalg.svd(G, compute_uv=False)[-1] > 1e-2
            and np.linalg.norm(box.contacts(x) - fingers.tip_positions(q)) < 1e-12)


def hand_dynamics(fingers, box, q, x, xd):
    J, _ = fingers.jac(q, np.zeros(4))
    qd = np.linalg.solve(J, box.G(x).T @ xd)
    M_f, C_f, N_f = fingers.terms(q, qd)
    J, Jd = fingers.jac(q, qd)
    d = constrained_dynamics(box.M, box.C, box.N, M_f, C_f, N_f, J, box.G(x), Jd,
                             box.Gdot(x, xd))
    return d, qd, (M_f, C_f, N_f, J, Jd)


def ik(fingers, box, x, q0):
    """θ with tip(θ) = contacts(x), by a Newton-type solve (independent of J⁻¹Gᵀ)."""
    target = box.contacts(x)

    def f(q):
        return fingers.tip_positions(q) - target, fingers.jac(q, np.zeros(4))[0]
    sol = root(f, q0, jac=True, method="hybr", options={"xtol": 1e-15})
    assert np.linalg.norm(f(sol.x)[0]) < 1e-13
    return sol.x


# ----------------------------------------------------------------------------- Theorem 3.2
@SETTINGS
@given(seeds)
def test_theorem_3_2_on_planar_hand(seed):
    rng, fingers, box, q, x = random_hand(seed)
    assume(well_posed(fingers, box, q, x))
    xd = rng.normal(size=3) * np.array([0.1, 0.1, 1.0])
    d, qd, _ = hand_dynamics(fingers, box, q, x, xd)

    # (1) M̃ symmetric positive definite; and its quadratic form is the kinetic energy
    #     ½θ̇ᵀM_fθ̇ + ½ẋᵀM_oẋ with θ̇ taken from the inverse kinematics of the constraint.
    assert np.allclose(d.M, d.M.T, rtol=0, atol=1e-15 * np.abs(d.M).max())
    assert np.linalg.eigvalsh(d.M).min() > 0

    eps = 1e-5
    qp, qm = ik(fingers, box, x + eps * xd, q), ik(fingers, box, x - eps * xd, q)
    qd_ik = (qp - qm) / (2 * eps)
    assert np.allclose(qd_ik, qd, rtol=1e-6, atol=1e-7 * np.abs(qd).max())   # θ̇ = 𝒜ẋ (4.3)
    M_f = fingers.terms(q, qd)[0]
    T = 0.5 * qd_ik @ M_f @ qd_ik + 0.5 * xd @ box.M @ xd
    assert 0.5 * xd @ d.M @ xd == pytest.approx(T, rel=1e-6)

    # (2) dM̃/dt − 2C̃ skew, dM̃/dt by central differences along the constraint-consistent
    #     motion x(t) = x + tẋ, θ(t) = IK(x(t)).
    Mp = hand_dynamics(fingers, box, qp, x + eps * xd, xd)[0].M
    Mm = hand_dynamics(fingers, box, qm, x - eps * xd, xd)[0].M
    Mdot = (Mp - Mm) / (2 * eps)
    S = Mdot - 2 * d.C
    scale = np.abs(Mdot).max() + 2 * np.abs(d.C).max()
    assert np.abs(S + S.T).max() < 1e-6 * scale
    # the check can fail: C̃ without its 𝒜ᵀM_f𝒜̇ term is not skew-consistent
    S_bad = Mdot - 2 * (d.C - d.A.T @ M_f @ d.Adot)
    assert np.abs(S_bad + S_bad.T).max() > 1e-3 * scale


@SETTINGS
@given(seeds)
def test_constrained_acceleration_matches_lagrange_multiplier_kkt(seed):
    """Independent oracle: the full system M_fθ̈ + C_fθ̇ + N_f = τ − Jᵀλ (3.4),
    M_oẍ + C_oẋ + N_o = Gλ (3.5), Jθ̈ + J̇θ̇ = Gᵀẍ + Ġᵀẋ (derivative of 3.6), one KKT solve."""
    rng, fingers, box, q, x = random_hand(seed)
    assume(well_posed(fingers, box, q, x))
    xd = rng.normal(size=3) * np.array([0.2, 0.2, 2.0])
    tau = rng.normal(size=4) * 0.3
    d, qd, (M_f, C_f, N_f, J, Jd) = hand_dynamics(fingers, box, q, x, xd)
    G, Gd = box.G(x), box.Gdot(x, xd)

    K = np.block([[M_f, np.zeros((4, 3)), J.T],
                  [np.zeros((3, 4)), box.M, -G],
                  [J, -G.T, np.zeros((4, 4))]])
    rhs = np.concatenate([tau - C_f @ qd - N_f, -box.C @ xd - box.N, Gd.T @ xd - Jd @ qd])
    sol = np.linalg.solve(K, rhs)
    qdd, xdd, lam = sol[:4], sol[4:7], sol[7:]

    F = object_force(G, J, tau)
    lhs = d.M @ xdd + d.C @ xd + d.N                                     # eq. 3.8 / 4.4–4.6
    assert np.allclose(lhs, F, rtol=1e-8, atol=1e-9 * (np.abs(F).max() + np.abs(d.N).max()))
    xdd_red = np.linalg.solve(d.M, F - d.C @ xd - d.N)
    assert np.allclose(xdd_red, xdd, rtol=1e-7, atol=1e-8 * np.abs(xdd).max())
    assert np.allclose(d.A @ xdd + d.Adot @ xd, qdd, rtol=1e-7,             # θ̈ of eq. 4.8
                       atol=1e-8 * np.abs(qdd).max())
    # contact forces solved from the finger equation (3.4) are the multipliers
    f_c = np.linalg.solve(J.T, tau - M_f @ qdd - C_f @ qd - N_f)
    assert np.allclose(f_c, lam, rtol=1e-7, atol=1e-9 * np.abs(lam).max())


@SETTINGS
@given(seeds)
def test_power_balance_and_object_force(seed):
    rng, fingers, box, q, x = random_hand(seed)
    assume(well_posed(fingers, box, q, x))
    xd, tau = rng.normal(size=3), rng.normal(size=4)
    d, qd, (_, _, _, J, _) = hand_dynamics(fingers, box, q, x, xd)
    F = object_force(box.G(x), J, tau)
    assert F @ xd == pytest.approx(tau @ qd, rel=1e-9, abs=1e-12)        # virtual work
    assert np.allclose(d.A.T @ tau, F, rtol=1e-10, atol=1e-12)           # F = 𝒜ᵀτ (4.7)


@pytest.mark.parametrize("seed", [3, 11])
def test_energy_conserved_along_integrated_constrained_motion(seed):
    """τ = 0: the reduced dynamics M̃ẍ + C̃ẋ + Ñ = 0 with θ̇ = 𝒜ẋ must conserve the total
    energy (kinetic + Pinocchio's potential of the fingers + m g y of the box) and the grasp."""
    rng, fingers, box, q0, x0 = random_hand(seed)
    assert well_posed(fingers, box, q0, x0)
    xd0 = rng.normal(size=3) * np.array([0.05, 0.05, 0.5])

    def rhs(t, s):
        q, x, xd = s[:4], s[4:7], s[7:]
        d, qd, _ = hand_dynamics(fingers, box, q, x, xd)
        return np.concatenate([qd, xd, np.linalg.solve(d.M, -d.C @ xd - d.N)])

    def energy(s):
        q, x, xd = s[:4], s[4:7], s[7:]
        J, _ = fingers.jac(q, np.zeros(4))
        qd = np.linalg.solve(J, box.G(x).T @ xd)
        M_f = fingers.terms(q, qd)[0]
        return (0.5 * qd @ M_f @ qd + 0.5 * xd @ box.M @ xd + fingers.potential(q)
                + box.m * GRAV * x[1])

    s0 = np.concatenate([q0, x0, xd0])
    sol = solve_ivp(rhs, (0, 0.1), s0, method="DOP853", rtol=1e-9, atol=1e-10)
    assert sol.success
    E = np.array([energy(s) for s in sol.y.T])
    moved = np.abs(sol.y[4:7, -1] - x0).max()
    assert moved > 1e-3                                                  # it really moved
    kinetic_swing = np.ptp([0.5 * s[7:] @ box.M @ s[7:] for s in sol.y.T])
    # measured: ~1e-11 J; dropping 𝒜ᵀM_f𝒜̇ from C̃ gives ~2e-2 J over the same run
    assert np.ptp(E) < 1e-7 * max(kinetic_swing, abs(E[0]))
    # the holonomic grasp constraint is kept by θ̇ = 𝒜ẋ
    drift = max(np.linalg.norm(fingers.tip_positions(s[:4]) - box.contacts(s[4:7]))
                for s in sol.y.T)
    assert drift < 1e-8


# ----------------------------------------------------------------------------- eq. 2.6 and H
@SETTINGS
@given(seeds)
def test_internal_force_basis_matches_eq_2_6(seed):
    rng, fingers, box, q, x = random_hand(seed, antipodal=True)
    assume(well_posed(fingers, box, q, x))
    phi, r = x[2], box.r[1][0]
    c, s = np.cos(phi), np.sin(phi)
    G_26 = np.array([[1, 0, 1, 0], [0, 1, 0, 1], [r * s, -r * c, -r * s, r * c]])
    assert np.allclose(box.G(x), G_26, atol=1e-14)                       # eq. 2.6
    H = internal_force_basis(box.G(x))
    assert H.shape == (1, 4)
    assert np.allclose(box.G(x) @ H.T, 0, atol=1e-12)
    assert np.allclose(H @ H.T, np.eye(1), atol=1e-12)
    v = np.array([c, s, -c, -s]) / np.sqrt(2)
    assert abs(H[0] @ v) == pytest.approx(1.0, abs=1e-12)
    # a squeeze along the line of the fingertips exerts no net force on the box
    J, _ = fingers.jac(q, np.zeros(4))
    tau = joint_torques(J, box.G(x), np.zeros(3), np.array([2.0]), H)
    assert np.allclose(object_force(box.G(x), J, tau), 0, atol=1e-12)


def _random_full_rank(rng, p, m):
    while True:
        G = rng.normal(size=(p, m))
        if np.linalg.cond(G) < 1e3:
            return G


@SETTINGS
@given(seeds, st.integers(1, 4), st.integers(1, 4))
def test_internal_force_basis_orthonormal_and_sign_convention(seed, p, k):
    rng = np.random.default_rng(seed)
    G = _random_full_rank(rng, p, p + k)
    H = internal_force_basis(G)
    assert H.shape == (k, p + k)
    assert np.allclose(G @ H.T, 0, atol=1e-12 * np.abs(G).max())
    assert np.allclose(H @ H.T, np.eye(k), atol=1e-12)
    for row in H:                                   # documented default convention
        assert convention_ok(row)
    # aligned with a reference: the closest basis of N(G) to a perturbed copy of H
    Q = sla.expm(0.1 * (lambda A: A - A.T)(rng.normal(size=(k, k))))  # small rotation
    ref = Q @ H
    Ha = internal_force_basis(G, reference=ref)
    assert np.allclose(Ha, ref, atol=1e-10)
    assert np.allclose(G @ Ha.T, 0, atol=1e-12 * np.abs(G).max())


@SETTINGS
@given(seeds, st.integers(1, 3), st.integers(1, 3))
def test_aligned_basis_is_continuous_under_small_changes_of_G(seed, p, k):
    rng = np.random.default_rng(seed)
    G = _random_full_rank(rng, p, p + k)
    H0 = internal_force_basis(G)
    dG = rng.normal(size=G.shape)
    for delta in (1e-3, 1e-5):
        H1 = internal_force_basis(G + delta * dG, reference=H0)
        assert np.abs(H1 - H0).max() < 50 * delta * np.abs(dG).max() * np.linalg.norm(
            np.linalg.pinv(G), 2)


def test_aligned_basis_tracks_a_full_turn_of_the_eq_2_6_grasp():
    r = 0.05
    H_prev, jumps, signs = None, [], []
    for phi in np.linspace(0, 2 * np.pi, 721):
        c, s = np.cos(phi), np.sin(phi)
        G = np.array([[1, 0, 1, 0], [0, 1, 0, 1], [r * s, -r * c, -r * s, r * c]])
        H = internal_force_basis(G, reference=H_prev)
        if H_prev is not None:
            jumps.append(np.abs(H - H_prev).max())
        signs.append(np.sign(H[0] @ np.array([c, s, -c, -s])))
        H_prev = H
    assert max(jumps) < 0.01                        # step 0.5°: |ΔH| ≈ 0.0087/√2
    assert len(set(signs)) == 1                     # never flipped
    # the unaligned default convention does flip somewhere on this loop (why reference exists)
    defaults = [np.sign(internal_force_basis(np.array(
        [[1, 0, 1, 0], [0, 1, 0, 1], [r * np.sin(t), -r * np.cos(t), -r * np.sin(t),
                                      r * np.cos(t)]]))[0] @ np.array(
        [np.cos(t), np.sin(t), -np.cos(t), -np.sin(t)])) for t in np.linspace(0, 2 * np.pi, 73)]
    assert len(set(defaults)) == 2


def test_align_rows_rejects_orthogonal_reference():
    B = np.array([[1.0, 0, 0]])
    with pytest.raises(SingularityError, match="align_rows"):
        align_rows(B, np.array([[0.0, 1.0, 0]]))
    with pytest.raises(DimensionError):
        internal_force_basis(np.array([[1.0, 0, 0]]), reference=np.ones((1, 2)))


# ----------------------------------------------------------------------------- eqs. 3.9, 4.13
@SETTINGS
@given(seeds, st.integers(1, 4), st.integers(0, 3))
def test_joint_torques_and_split_forces(seed, p, k):
    rng = np.random.default_rng(seed)
    m = p + k
    G = _random_full_rank(rng, p, m)
    J = _random_full_rank(rng, m, m)
    H = internal_force_basis(G)
    F_e, F_i = rng.normal(size=p), rng.normal(size=k)
    tau = joint_torques(J, G, F_e, F_i, H)
    # eq. 3.9, left form: τ = Jᵀ [G; H]⁻¹ (F_e; F_i)
    tau_39 = J.T @ np.linalg.solve(np.vstack([G, H]), np.concatenate([F_e, F_i]))
    assert np.allclose(tau, tau_39, rtol=1e-9, atol=1e-10 * np.abs(tau_39).max())
    Fe2, Fi2 = split_forces(J, G, tau, H)                                # eq. 4.13
    assert np.allclose(Fe2, F_e, atol=1e-9) and np.allclose(Fi2, F_i, atol=1e-9)
    assert np.allclose(object_force(G, J, tau), F_e, atol=1e-9)          # F_i is internal
    # default H when F_i is given without one
    assert np.allclose(joint_torques(J, G, F_e, F_i), tau, rtol=1e-12, atol=1e-12)
    assert np.allclose(joint_torques(J, G, F_e), joint_torques(J, G, F_e, np.zeros(k), H),
                       atol=1e-12)


def test_split_forces_rejects_bad_H():
    G = np.array([[1.0, 0, 1, 0], [0, 1, 0, 1], [0.0, -1, 0, 1]])
    with pytest.raises(ValueError, match="split_forces: H must have orthonormal rows"):
        split_forces(np.eye(4), G, np.ones(4), np.array([[1.0, 0, 0, 0]]))
    with pytest.raises(SingularityError, match="joint_torques: G is not full row rank"):
        joint_torques(np.eye(4), np.vstack([G[:2], G[:1]]), np.ones(3))


# ----------------------------------------------------------------------------- eq. 4.2
def test_block_diag_dynamics_matches_two_branch_pinocchio_model():
    rng = np.random.default_rng(7)
    specs = [(-0.06, 0.1, 0.08, 0.3, 0.2, "left"), (0.06, 0.12, 0.07, 0.25, 0.15, "right")]
    both, left, right = Fingers(specs), Fingers(specs[:1]), Fingers(specs[1:])
    q, v = rng.normal(size=4), rng.normal(size=4)
    M, C, N = block_diag_dynamics([left.terms(q[:2], v[:2]), right.terms(q[2:], v[2:])])
    Mb, Cb, Nb = both.terms(q, v)
    assert np.allclose(M, Mb, atol=1e-14) and np.allclose(C, Cb, atol=1e-14)
    assert np.allclose(N, Nb, atol=1e-14)
    M2, _, N2 = block_diag_dynamics([(np.eye(2), np.zeros((2, 2)), None), (np.eye(1), [[0.0]], [1.0])])
    assert M2.shape == (3, 3) and np.allclose(N2, [0, 0, 1])
    with pytest.raises(DimensionError):
        block_diag_dynamics([(np.eye(2), np.zeros((3, 3)), None)])


# ----------------------------------------------------------------------------- special cases
@SETTINGS
@given(seeds)
def test_cartesian_dynamics_eq_3_10(seed):
    """G = I, M_o = 0: M̃ is the operational-space inertia (J M⁻¹ Jᵀ)⁻¹ and ẍ = Jθ̈ + J̇θ̇
    with θ̈ from Pinocchio's ABA satisfies M̃ẍ + C̃ẋ + Ñ = J⁻ᵀτ."""
    rng = np.random.default_rng(seed)
    arm = Fingers([(0.0, *rng.uniform(0.2, 0.5, 2), *rng.uniform(0.5, 3, 2), "arm")])
    q = np.array([rng.uniform(-np.pi, np.pi), rng.choice([-1, 1]) * rng.uniform(0.3, 2.8)])
    v, tau = rng.normal(size=2), rng.normal(size=2)
    M, C, N = arm.terms(q, v)
    J, Jd = arm.jac(q, v)
    d = cartesian_dynamics(M, C, N, J, Jd)
    assert np.allclose(d.M, np.linalg.inv(J @ np.linalg.solve(M, J.T)), rtol=1e-9)
    qdd = pin.aba(arm.model, arm.data, q, v, tau)
    xd, xdd = J @ v, J @ qdd + Jd @ v
    F = np.linalg.solve(J.T, tau)
    assert np.allclose(d.M @ xdd + d.C @ xd + d.N, F, rtol=1e-8,
                       atol=1e-9 * (np.abs(F).max() + np.abs(d.N).max()))


@SETTINGS
@given(seeds)
def test_surface_following_on_a_circle(seed):
    """Tip of a 2-link arm on the circle 𝒢(α) = c + ρ(cos α, sin α); oracle: the KKT system
    with a massless "object" α (M_o = 0): Mθ̈ + Cθ̇ + N = τ − Jᵀλ, 0 = D𝒢ᵀλ,
    Jθ̈ + J̇θ̇ = D𝒢 α̈ + Ḋ𝒢 α̇."""
    rng = np.random.default_rng(seed)
    arm = Fingers([(0.0, *rng.uniform(0.2, 0.5, 2), *rng.uniform(0.5, 3, 2), "arm")])
    q = np.array([rng.uniform(-np.pi, np.pi), rng.choice([-1, 1]) * rng.uniform(0.3, 2.8)])
    alpha, rho, ad = rng.uniform(-np.pi, np.pi), rng.uniform(0.1, 1.0), rng.normal()
    tau = rng.normal(size=2)
    D = rho * np.array([[-np.sin(alpha)], [np.cos(alpha)]])
    Dd = rho * ad * np.array([[-np.cos(alpha)], [-np.sin(alpha)]])
    J0, _ = arm.jac(q, np.zeros(2))
    v = np.linalg.solve(J0, D[:, 0] * ad)
    M, C, N = arm.terms(q, v)
    J, Jd = arm.jac(q, v)
    d = surface_following_dynamics(M, C, N, J, Jd, D, Dd)
    K = np.block([[M, np.zeros((2, 1)), J.T], [np.zeros((1, 3)), -D.T], [J, -D, np.zeros((2, 2))]])
    sol = np.linalg.solve(K, np.concatenate([tau - C @ v - N, [0.0], Dd[:, 0] * ad - Jd @ v]))
    add = sol[2]
    F = object_force(D.T, J, tau)
    assert (d.M @ [add] + d.C @ [ad] + d.N)[0] == pytest.approx(F[0], rel=1e-8, abs=1e-9)


# ----------------------------------------------------------------------------- bad input
def test_bad_input_errors():
    z2, z3 = np.zeros((2, 2)), np.zeros((3, 3))
    G = np.array([[1.0, 0], [0, 1], [0, 1]])
    J_sing = np.array([[1.0, 2.0], [2.0, 4.0]])
    with pytest.raises(SingularityError, match=r"constrained_dynamics: J is singular \(cond"):
        constrained_dynamics(None, None, None, np.eye(2), z2, np.zeros(2), J_sing, G, z2, G * 0)
    with pytest.raises(SingularityError, match="object_force: J is singular"):
        object_force(np.eye(2), J_sing, np.ones(2))
    with pytest.raises(DimensionError, match="constrained_dynamics: C_f"):
        constrained_dynamics(None, None, None, np.eye(2), z3, np.zeros(2), np.eye(2), np.eye(2),
                             z2, z2)
    with pytest.raises(DimensionError, match="constrained_dynamics: M_o"):
        constrained_dynamics(z2, None, None, np.eye(2), z2, np.zeros(2), np.eye(2), G, z2, G)
    with pytest.raises(DimensionError, match="must be square"):
        constrained_dynamics(None, None, None, np.eye(3), z3, np.zeros(3), np.ones((2, 3)),
                             np.eye(2), np.zeros((2, 3)), z2)
    with pytest.raises(ValueError, match="constrained_dynamics: N_f contains NaN"):
        constrained_dynamics(None, None, None, np.eye(2), z2, [np.nan, 0], np.eye(2), np.eye(2),
                             z2, z2)
    with pytest.raises(DimensionError, match="object_force: tau"):
        object_force(np.eye(2), np.eye(2), np.ones(3))
