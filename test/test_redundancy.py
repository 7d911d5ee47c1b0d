"""Tests of grasp_control.mechanics.redundancy (thesis §3.5, App. I of ch. 3 Props. 3.6–3.7,
ch. 4 eqs. 4.15–4.21).

Oracles: the thesis' three-link example (closed-form J, K's, stated partials, det J̄),
finite differences of the forward kinematics, numpy's inverse/pinv, a closed-form gradient
(integrable K), and Pinocchio (M, C, N, J, J̇, ABA) for the dynamics of the extended system.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from grasp_control.errors import DimensionError, SingularityError
from grasp_control.mechanics.constrained import constrained_dynamics
from grasp_control.mechanics.redundancy import (
    extended_grasp, extended_jacobian, extended_jacobian_inverse, integrability_defect,
    internal_motion_compose, internal_motion_split, is_integrable, null_space_rows)

SETTINGS = settings(max_examples=40, deadline=None)
angles = st.lists(st.floats(-np.pi, np.pi, allow_nan=False), min_size=3, max_size=3).map(np.array)
seeds = st.integers(0, 2**32 - 1)


def convention_ok(row):
    """Documented sign rule: the largest-magnitude entry is positive; among entries tied within
    1e-9 relative, the lowest index decides."""
    a = np.abs(row)
    return row[np.flatnonzero(a >= a.max() * (1 - 1e-9))[0]] > 0


# ----------------------------------------------------------------------------- the example
def fk3(th):
    """End point of the three-link planar arm, unit links, absolute link angles (§3.5)."""
    return np.array([np.cos(th).sum(), np.sin(th).sum()])


def J3(th):
    return np.array([-np.sin(th), np.cos(th)])


def K_theta3(th):
    return np.array([[0.0, 0.0, 1.0]])                       # g(θ) = θ3


def K_mathematica(th):
    t1, t2, t3 = th
    return np.array([[np.sin(t2 - t3), -np.sin(t1 - t3), np.sin(t1 - t2)]])


@SETTINGS
@given(angles)
def test_example_jacobian_is_the_derivative_of_fk(th):
    eps = 1e-6
    Jfd = np.column_stack([(fk3(th + eps * e) - fk3(th - eps * e)) / (2 * eps) for e in np.eye(3)])
    assert np.allclose(J3(th), Jfd, atol=1e-9)


@SETTINGS
@given(angles)
def test_K_theta3_integrable_and_valid_where_theta1_ne_theta2(th):
    assert is_integrable(K_theta3, th)
    assert integrability_defect(K_theta3, th) < 1e-12
    Jbar = extended_jacobian(J3(th), K_theta3(th))
    assert np.linalg.det(Jbar) == pytest.approx(np.sin(th[1] - th[0]), abs=1e-12)
    assume(abs(np.sin(th[1] - th[0])) > 1e-3)
    Jinv = extended_jacobian_inverse(J3(th), K_theta3(th))      # general inverse path
    assert np.allclose(Jbar @ Jinv, np.eye(3), atol=1e-9)
    assert np.allclose(Jinv, np.linalg.inv(Jbar), rtol=1e-9, atol=1e-9)


def test_K_theta3_invalid_when_first_two_links_aligned():
    th = np.array([0.4, 0.4, -1.0])
    with pytest.raises(SingularityError, match=r"extended_jacobian_inverse: J̄ = \[J; K\] is singular"):
        extended_jacobian_inverse(J3(th), K_theta3(th))


@SETTINGS
@given(angles)
def test_K_mathematica_spans_null_space_and_is_not_integrable(th):
    K = K_mathematica(th)
    assert np.allclose(J3(th) @ K.T, 0, atol=1e-12)
    # the thesis' partials, by central differences
    eps = 1e-6
    e1, e2 = np.eye(3)[0], np.eye(3)[1]
    dK1_d2 = (K_mathematica(th + eps * e2)[0, 0] - K_mathematica(th - eps * e2)[0, 0]) / (2 * eps)
    dK2_d1 = (K_mathematica(th + eps * e1)[0, 1] - K_mathematica(th - eps * e1)[0, 1]) / (2 * eps)
    assert dK1_d2 == pytest.approx(np.cos(th[1] - th[2]), abs=1e-8)
    assert dK2_d1 == pytest.approx(-np.cos(th[0] - th[2]), abs=1e-8)
    # closed-form asymmetries: cos(θ2−θ3)+cos(θ1−θ3), cos(θ2−θ3)+cos(θ1−θ2), cos(θ1−θ3)+cos(θ1−θ2)
    a, b, c = th[0] - th[1], th[1] - th[2], th[0] - th[2]
    expected = max(abs(np.cos(b) + np.cos(c)), abs(np.cos(b) + np.cos(a)), abs(np.cos(c) + np.cos(a)))
    assert integrability_defect(K_mathematica, th) == pytest.approx(expected, abs=1e-8)
    assert expected > 0.5                           # never closed: bounded away from zero
    assert not is_integrable(K_mathematica, th)
    # |det J̄| = det(JJᵀ) since K = −(row₁ × row₂) of J
    J = J3(th)
    with np.errstate(divide="ignore", invalid="ignore"):   # LAPACK det of an exactly singular JJᵀ
        dets = abs(np.linalg.det(extended_jacobian(J, K))), np.linalg.det(J @ J.T)
    assert dets[0] == pytest.approx(dets[1], abs=1e-12)


@SETTINGS
@given(angles)
def test_is_integrable_on_a_nonconstant_gradient(th):
    def grad(t):   # D g for g = sin θ1 cos θ2 + θ3² ; and g2 = θ1 θ2 θ3
        return np.array([[np.cos(t[0]) * np.cos(t[1]), -np.sin(t[0]) * np.sin(t[1]), 2 * t[2]],
                         [t[1] * t[2], t[0] * t[2], t[0] * t[1]]])
    assert is_integrable(grad, th)
    assert integrability_defect(grad, th) < 1e-8

    def not_grad(t):
        G = grad(t)
        G[1, 0] += t[1]                             # ∂/∂θ2 of the new entry ≠ ∂/∂θ1 of K[1,1]
        return G
    assert not is_integrable(not_grad, th)
    assert integrability_defect(not_grad, th) == pytest.approx(1.0, abs=1e-8)


@SETTINGS
@given(angles)
def test_null_space_rows_on_example(th):
    J = J3(th)
    assume(np.linalg.svd(J, compute_uv=False)[-1] > 1e-3)
    K = null_space_rows(J)
    Km = K_mathematica(th)
    assert np.allclose(K @ K.T, 1.0, atol=1e-12) and np.allclose(J @ K.T, 0, atol=1e-12)
    assert abs(K[0] @ Km[0]) == pytest.approx(np.linalg.norm(Km), rel=1e-10)  # parallel
    assert convention_ok(K[0])                                                 # convention
    # (J⁺ Kᵀ) = J̄⁻¹ for orthonormal K ⊂ N(J), against numpy's inverse and pinv
    Jinv = extended_jacobian_inverse(J, K)
    assert np.allclose(Jinv, np.linalg.inv(extended_jacobian(J, K)), atol=1e-9)
    assert np.allclose(Jinv[:, :2], np.linalg.pinv(J), atol=1e-9)
    # reference alignment keeps the sign of the reference
    assert np.allclose(null_space_rows(J, reference=-K), -K, atol=1e-12)


def test_null_space_rows_rejects_rank_deficient_J():
    th = np.array([0.3, 0.3, 0.3])                  # fully stretched: rank J = 1
    with pytest.raises(SingularityError, match="null_space_rows: J is not full row rank"):
        null_space_rows(J3(th))
    with pytest.raises(SingularityError):
        extended_jacobian_inverse(J3(th), K_mathematica(np.array([0.3, 0.3, 1.0])))


@SETTINGS
@given(seeds, st.integers(1, 4), st.integers(1, 3))
def test_extended_jacobian_invertible_wherever_J_full_row_rank(seed, n, r):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(n, n + r))
    s = np.linalg.svd(J, compute_uv=False)
    assume(s[-1] > 1e-2 * s[0])
    K = null_space_rows(J)
    Jbar = extended_jacobian(J, K)
    assert Jbar.shape == (n + r, n + r)
    # singular values of J̄ are those of J plus r ones (rows of K orthonormal, ⟂ rows of J)
    sb = np.sort(np.linalg.svd(Jbar, compute_uv=False))
    assert np.allclose(sb, np.sort(np.concatenate([s, np.ones(r)])), atol=1e-10)
    Jinv = extended_jacobian_inverse(J, K)
    assert np.allclose(Jinv @ Jbar, np.eye(n + r), atol=1e-9)
    assert np.allclose(Jinv, np.hstack([np.linalg.pinv(J), K.T]), atol=1e-9)
    # a non-orthonormal completion (K scaled and mixed) goes through the general inverse
    K2 = rng.normal(size=(r, r)) @ K + 0.1 * rng.normal(size=(r, n)) @ J
    assume(np.linalg.cond(extended_jacobian(J, K2)) < 1e6)
    assert np.allclose(extended_jacobian_inverse(J, K2) @ extended_jacobian(J, K2),
                       np.eye(n + r), atol=1e-7)


# ----------------------------------------------------------------------------- eqs. 4.15–4.21
def test_extended_grasp_blocks():
    G = np.arange(6.0).reshape(2, 3)
    Gb = extended_grasp(G, 2)
    assert Gb.shape == (4, 5)
    assert np.array_equal(Gb.T[:3, :2], G.T) and np.array_equal(Gb.T[3:, 2:], np.eye(2))
    assert not Gb.T[:3, 2:].any() and not Gb.T[3:, :2].any()
    with pytest.raises(ValueError):
        extended_grasp(G, -1)


@SETTINGS
@given(seeds, st.integers(1, 3), st.integers(0, 2), st.integers(1, 3))
def test_internal_motion_compose_then_split(seed, p, extra, r):
    """Object motion ẋ_e (p), internal motion ẋ_i (r); G (p×n), J (n×(n+r)), n = p + extra."""
    rng = np.random.default_rng(seed)
    n = p + extra
    J = rng.normal(size=(n, n + r))
    G = rng.normal(size=(p, n))
    assume(np.linalg.cond(J) < 1e3 and np.linalg.cond(G) < 1e3)
    K = null_space_rows(J)
    xe, xi = rng.normal(size=p), rng.normal(size=r)
    thd = internal_motion_compose(J, K, G, xe, xi)
    assert np.allclose(J @ thd, G.T @ xe, atol=1e-10)             # grasp constraint (4.15)
    assert np.allclose(K @ thd, xi, atol=1e-10)
    assert np.allclose(thd, np.linalg.pinv(J) @ G.T @ xe + K.T @ xi, atol=1e-10)  # (4.18)
    xe2, xi2 = internal_motion_split(J, K, G, thd)                 # (4.20), (4.21)
    assert np.allclose(xe2, xe, atol=1e-9) and np.allclose(xi2, xi, atol=1e-9)
    # 𝒜 = J̄⁻¹Ḡᵀ of eq. 4.17
    A = np.linalg.solve(extended_jacobian(J, K), extended_grasp(G, r).T)
    assert np.allclose(A @ np.concatenate([xe, xi]), thd, atol=1e-10)


@SETTINGS
@given(angles, st.floats(-2, 2), st.floats(-2, 2), st.floats(-2, 2))
def test_compose_split_with_theta3_completion(th, vx, vy, w):
    """K = [0 0 1] (not in N(J)): general J̄⁻¹ path, G = None (nil payload, G = I)."""
    assume(abs(np.sin(th[1] - th[0])) > 1e-2)
    J, K = J3(th), K_theta3(th)
    thd = internal_motion_compose(J, K, None, np.array([vx, vy]), np.array([w]))
    assert np.allclose(J @ thd, [vx, vy], atol=1e-8) and thd[2] == pytest.approx(w, abs=1e-9)
    xe, xi = internal_motion_split(J, K, None, thd)
    assert np.allclose(xe, [vx, vy], atol=1e-8) and np.allclose(xi, [w], atol=1e-9)


def test_bad_input():
    J = J3(np.array([0.1, 0.9, 2.0]))
    with pytest.raises(DimensionError, match="extended_jacobian: K"):
        extended_jacobian(J, np.ones((2, 3)))
    with pytest.raises(DimensionError, match="internal_motion_split: thetadot"):
        internal_motion_split(J, null_space_rows(J), None, np.ones(2))
    with pytest.raises(ValueError, match="is_integrable: eps and tol must be > 0"):
        is_integrable(K_theta3, np.zeros(3), eps=0)
    with pytest.raises(DimensionError, match="K_fun"):
        integrability_defect(lambda t: np.ones((1, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        null_space_rows(np.array([[np.nan, 0, 0]]))


# ----------------------------------------------------------------------------- dynamics, §3.5
def three_link_arm(masses):
    model = pin.Model()
    model.gravity.linear = np.array([0.0, -9.81, 0.0])
    parent = 0
    for i, m in enumerate(masses):
        place = pin.SE3(np.eye(3), np.array([1.0 if i else 0.0, 0, 0]))
        parent = model.addJoint(parent, pin.JointModelRZ(), place, f"j{i}")
        model.appendBodyToJoint(parent, pin.Inertia(m, np.array([0.5, 0, 0]),
                                                    np.diag([1e-4, m / 12, m / 12])),
                                pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", parent, 0, pin.SE3(np.eye(3), np.array([1.0, 0, 0])),
                             pin.FrameType.OP_FRAME))
    return model


@settings(max_examples=30, deadline=None)
@given(seeds)
def test_redundant_dynamics_with_extended_jacobian(seed):
    """M̃(ẍ; ÿ) + C̃(ẋ; ẏ) + Ñ = J̄⁻ᵀτ with J̄ = [J; K] and G = I (§3.5), for the unit-link
    three-link arm (Pinocchio, relative joint angles q, absolute angles θ = Tq) and the
    thesis' K(θ). Oracle: ABA; plus Theorem 3.2 for the extended system."""
    rng = np.random.default_rng(seed)
    model = three_link_arm(rng.uniform(0.5, 3.0, 3))
    data = model.createData()
    fid = model.getFrameId("tip")
    T = np.tril(np.ones((3, 3)))
    q = rng.uniform(-np.pi, np.pi, 3)
    assume(np.linalg.svd(J3(T @ q), compute_uv=False)[-1] > 0.1)
    v, tau = rng.normal(size=3), rng.normal(size=3)
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def parts(q, v):
        M = pin.crba(model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, v).copy()
        N = pin.computeGeneralizedGravity(model, data, q).copy()
        pin.computeJointJacobians(model, data, q)
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, fid, LWA)[:2]
        Jd = pin.getFrameJacobianTimeVariation(model, data, fid, LWA)[:2]
        th, thd = T @ q, T @ v
        K = K_mathematica(th) @ T
        t1, t2, t3 = th
        Kd_abs = np.array([[np.cos(t2 - t3) * (thd[1] - thd[2]), -np.cos(t1 - t3) * (thd[0] - thd[2]),
                            np.cos(t1 - t2) * (thd[0] - thd[1])]])
        Jbar, Jbar_d = np.vstack([J, K]), np.vstack([Jd, Kd_abs @ T])
        return M, C, N, J, Jbar, Jbar_d

    M, C, N, J, Jbar, Jbar_d = parts(q, v)
    assert np.allclose(J, J3(T @ q) @ T, atol=1e-12)      # the example's J, in relative angles
    d = constrained_dynamics(None, None, None, M, C, N, Jbar, np.eye(3), Jbar_d, np.zeros((3, 3)))
    qdd = pin.aba(model, data, q, v, tau)
    z, zdd = Jbar @ v, Jbar @ qdd + Jbar_d @ v
    F = np.linalg.solve(Jbar.T, tau)
    assert np.allclose(d.M @ zdd + d.C @ z + d.N, F, rtol=1e-8,
                       atol=1e-9 * (np.abs(F).max() + np.abs(d.N).max()))
    assert np.linalg.eigvalsh(d.M).min() > 0
    eps = 1e-6
    def Mtilde(qq):
        M_, C_, N_, _, Jb, Jbd = parts(qq, v)
        return constrained_dynamics(None, None, None, M_, C_, N_, Jb, np.eye(3), Jbd,
                                    np.zeros((3, 3))).M
    Mp, Mm = Mtilde(q + eps * v), Mtilde(q - eps * v)
    S = (Mp - Mm) / (2 * eps) - 2 * d.C
    assert np.abs(S + S.T).max() < 1e-6 * (np.abs(d.C).max() + np.abs(Mp - Mm).max() / eps)
