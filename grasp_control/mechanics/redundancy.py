"""Kinematic redundancy: internal motions and the extended Jacobian (Murray 1990, §3.5,
Appendix I of ch. 3, ch. 4 §4.4 "Internal motions").

For a full-row-rank J (n×m, m > n) the internal motions are 𝒩(J). With K (m−n × m) completing
J, the extended Jacobian J̄ = [J; K] is invertible (Prop. 3.6) and defines the internal motion
ẏ = K θ̇:

    (ẋ; ẏ) = J̄ θ̇.

If the rows of K are orthonormal and span 𝒩(J), J̄⁻¹ = (J⁺ Kᵀ) with J⁺ = Jᵀ(JJᵀ)⁻¹ (§3.5). A
"coordinate" y with Dg = K exists iff every row of K is a closed one-form,
∂K_ij/∂θ_k = ∂K_ik/∂θ_j (Prop. 3.7).

With a payload (eqs. 4.15–4.21): Ḡᵀ = [[Gᵀ, 0], [0, I]] (4.16), 𝒜 = J̄⁻¹Ḡᵀ, so that
θ̇ = J⁺Gᵀẋ_e + Kᵀẋ_i (4.17–4.18) and, inversely, ẋ_e = (Gᵀ)⁺Jθ̇, ẋ_i = Kθ̇ (4.20–4.21). The dynamics
of a redundant system are :func:`grasp_control.mechanics.constrained.constrained_dynamics`
with J̄ and Ḡ in place of J and G (J̄̇ = [J̇; K̇]).

Pure functions of matrices (numpy/scipy).
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import scipy.linalg as sla

from grasp_control.errors import DimensionError, SingularityError
from grasp_control.mechanics.constrained import COND_MAX, _mat, _sign_convention, _vecn, align_rows

__all__ = ["null_space_rows", "extended_jacobian", "extended_jacobian_inverse",
           "integrability_defect", "is_integrable", "extended_grasp", "internal_motion_split",
           "internal_motion_compose"]


def _rank_check(J: np.ndarray, fn: str) -> None:
    s = np.linalg.svd(J, compute_uv=False)
    if J.shape[0] > J.shape[1] or s.size == 0 or s[-1] <= s[0] / COND_MAX:
        raise SingularityError(f"{fn}: J is not full row rank (shape {J.shape}, "
                               f"singular values {np.array2string(s, precision=3)})")


def null_space_rows(J, reference=None) -> np.ndarray:
    """K ((m−n)×m) with orthonormal rows spanning the internal motions 𝒩(J) (§3.5, §4.4).

    J (n×m) must be full row rank (SingularityError otherwise: K would not have the constant
    rank m − n the thesis assumes). Basis convention as
    :func:`~grasp_control.mechanics.constrained.internal_force_basis`: without ``reference``,
    each row's largest-magnitude entry is positive; with ``reference`` (e.g. the previous K) the
    basis is rotated within 𝒩(J) to be closest to it, which keeps K continuous in time.
    """
    fn = "null_space_rows"
    J = _mat(J, "J", fn)
    _rank_check(J, fn)
    K = sla.null_space(J).T
    if reference is None:
        return _sign_convention(K)
    reference = np.asarray(reference, dtype=float)
    if reference.shape != K.shape:
        raise DimensionError(f"{fn}: reference must have shape {K.shape}, got {reference.shape}")
    return align_rows(K, reference)


def extended_jacobian(J, K) -> np.ndarray:
    """J̄ = [J; K] (§3.5, eq. 4.16); J (n×m), K ((m−n)×m)."""
    fn = "extended_jacobian"
    J = _mat(J, "J", fn)
    K = _mat(K, "K", fn, (J.shape[1] - J.shape[0], J.shape[1]))
    return np.vstack([J, K])


def extended_jacobian_inverse(J, K, atol: float = 1e-9) -> np.ndarray:
    """J̄⁻¹ for J̄ = [J; K] (§3.5, Prop. 3.6).

    If K has orthonormal rows (|KKᵀ − I| ≤ atol) that are orthogonal to the rows of J
    (|JKᵀ| ≤ atol·max|J|), returns the closed form (J⁺ Kᵀ), J⁺ = Jᵀ(JJᵀ)⁻¹. Otherwise (e.g.
    K = [0 0 1] for the three-link example) returns the general inverse of J̄ by an LU solve.
    Raises SingularityError if J is not full row rank or J̄ is singular.
    """
    fn = "extended_jacobian_inverse"
    J = _mat(J, "J", fn)
    K = _mat(K, "K", fn, (J.shape[1] - J.shape[0], J.shape[1]))
    Jbar = np.vstack([J, K])
    _rank_check(J, fn)
    k = K.shape[0]
    if (np.allclose(K @ K.T, np.eye(k), atol=atol, rtol=0)
            and np.allclose(J @ K.T, 0.0, atol=atol * max(1.0, np.abs(J).max()), rtol=0)):
        Jplus = J.T @ np.linalg.solve(J @ J.T, np.eye(J.shape[0]))
        return np.hstack([Jplus, K.T])
    c = np.linalg.cond(Jbar)
    if not np.isfinite(c) or c > COND_MAX:
        raise SingularityError(f"{fn}: J̄ = [J; K] is singular (cond {c:.3g}); "
                               f"K does not complete J here")
    return np.linalg.solve(Jbar, np.eye(Jbar.shape[0]))


def _dK(K_fun: Callable, theta: np.ndarray, eps: float, fn: str) -> np.ndarray:
    """dK[i, j, k] = ∂K_ij/∂θ_k by central differences."""
    K0 = _mat(K_fun(theta), "K_fun(theta)", fn, (None, theta.size))
    dK = np.empty(K0.shape + (theta.size,))
    for k in range(theta.size):
        e = np.zeros_like(theta)
        e[k] = eps
        Kp = _mat(K_fun(theta + e), "K_fun(theta + eps e_k)", fn, K0.shape)
        Km = _mat(K_fun(theta - e), "K_fun(theta - eps e_k)", fn, K0.shape)
        dK[:, :, k] = (Kp - Km) / (2 * eps)
    return dK


def integrability_defect(K_fun: Callable, theta, eps: float = 1e-5) -> float:
    """max over i, j, k of |∂K_ij/∂θ_k − ∂K_ik/∂θ_j| at θ (Prop. 3.7), by central
    differences with step ``eps`` (truncation error O(eps²·|∂³K|), round-off O(1e-16/eps)
    times |K|: about 1e-10 for the default step and O(1) entries).

    ``K_fun(theta)`` returns the (r×m) matrix K(θ). Zero (to that accuracy) iff each row of
    K is locally the differential of a function g_i(θ)."""
    fn = "integrability_defect"
    theta = _vecn(theta, np.asarray(theta).size, "theta", fn)
    if not eps > 0:
        raise ValueError(f"{fn}: eps must be > 0, got {eps}")
    dK = _dK(K_fun, theta, eps, fn)
    return float(np.abs(dK - np.swapaxes(dK, 1, 2)).max()) if dK.size else 0.0


def is_integrable(K_fun: Callable, theta, eps: float = 1e-5, tol: float = 1e-6) -> bool:
    """Prop. 3.7: True iff ∂K_ij/∂θ_k = ∂K_ik/∂θ_j for all i, j, k at θ, i.e. iff there is
    (locally) g with Dg = K and the internal motion y = g(θ) is a coordinate.

    Tested by central differences (:func:`integrability_defect`): the condition is declared to
    hold when the largest asymmetry is ≤ tol·max(1, max|∂K|). The default tol = 1e-6 is four
    orders of magnitude above the finite-difference error for O(1) entries and far below the
    asymmetry of a genuinely non-closed K (O(1) in the thesis' example). This checks the
    condition at one θ; call it at several points to test on a region."""
    fn = "is_integrable"
    theta = _vecn(theta, np.asarray(theta).size, "theta", fn)
    if not eps > 0 or not tol > 0:
        raise ValueError(f"{fn}: eps and tol must be > 0, got eps={eps}, tol={tol}")
    dK = _dK(K_fun, theta, eps, fn)
    if dK.size == 0:
        return True
    defect = np.abs(dK - np.swapaxes(dK, 1, 2)).max()
    return bool(defect <= tol * max(1.0, float(np.abs(dK).max())))


# ----------------------------------------------------------------------------- ch. 4 §4.4
def extended_grasp(G, n_internal: int) -> np.ndarray:
    """Ḡ with Ḡᵀ = [[Gᵀ, 0], [0, I]] (eq. 4.16), I of size ``n_internal`` (the internal
    motions ẋ_i that the extended constraint J̄ θ̇ = Ḡᵀ (ẋ_e; ẋ_i) carries, eq. 4.15).

    G (p×m) → Ḡ ((p + n_internal) × (m + n_internal))."""
    fn = "extended_grasp"
    G = _mat(G, "G", fn)
    if int(n_internal) != n_internal or n_internal < 0:
        raise ValueError(f"{fn}: n_internal must be a non-negative integer, got {n_internal}")
    return sla.block_diag(G, np.eye(int(n_internal)))


def _check_JKG(J, K, G, fn: str):
    J = _mat(J, "J", fn)
    n, m = J.shape
    K = _mat(K, "K", fn, (m - n, m))
    G = np.eye(n) if G is None else _mat(G, "G", fn, (None, n))
    return J, K, G


def internal_motion_split(J, K, G, thetadot) -> tuple[np.ndarray, np.ndarray]:
    """Split robot velocities into object and internal motion (rd of attach, eqs. 4.20–4.21):

        ẋ_e = (Gᵀ)⁺ J θ̇ = (GGᵀ)⁻¹ G J θ̇,      ẋ_i = K θ̇.

    The thesis writes G⁺ in eq. 4.20; dimensionally it is the left inverse of Gᵀ (for a
    θ̇ that satisfies J θ̇ ∈ ℛ(Gᵀ) it is exact; otherwise it is the least-squares ẋ_e).
    G = None means G = I (nil payload). Internal motions of the daughters (θ̇_R,i in 4.21)
    are passed through by the caller. J (n×m), K ((m−n)×m), G (p×n) full row rank."""
    fn = "internal_motion_split"
    J, K, G = _check_JKG(J, K, G, fn)
    thetadot = _vecn(thetadot, J.shape[1], "thetadot", fn)
    GGt = G @ G.T
    c = np.linalg.cond(GGt)
    if not np.isfinite(c) or c > COND_MAX:
        raise SingularityError(f"{fn}: G is not full row rank (cond GGᵀ {c:.3g})")
    xdot_e = np.linalg.solve(GGt, G @ (J @ thetadot))
    return xdot_e, K @ thetadot


def internal_motion_compose(J, K, G, xdot_e, xdot_i) -> np.ndarray:
    """Robot velocities from object and internal motion (wr of attach, eqs. 4.17–4.18):

        θ̇ = 𝒜 (ẋ_e; ẋ_i) = J̄⁻¹ Ḡᵀ (ẋ_e; ẋ_i) = J⁺ Gᵀ ẋ_e + Kᵀ ẋ_i

    (the last form when K has orthonormal rows spanning 𝒩(J); otherwise the general J̄⁻¹ is
    used, see :func:`extended_jacobian_inverse`). G = None means G = I. Accelerations are
    composed the same way plus the 𝒜̇ term of eq. 4.8."""
    fn = "internal_motion_compose"
    J, K, G = _check_JKG(J, K, G, fn)
    xdot_e = _vecn(xdot_e, G.shape[0], "xdot_e", fn)
    xdot_i = _vecn(xdot_i, K.shape[0], "xdot_i", fn)
    Jbar_inv = extended_jacobian_inverse(J, K)
    return Jbar_inv @ np.concatenate([G.T @ xdot_e, xdot_i])
