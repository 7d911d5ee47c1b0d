"""Rigid motions and twists (Murray 1990, §2.1).

Conventions (used by the whole library):

- A rigid motion g ∈ SE(3) is a 4×4 homogeneous matrix ``[[R, p], [0, 1]]``.
- Twist coordinates are ordered as in the thesis, ξ̂ = (v, ω) — linear part first. This is also
  Pinocchio's ``Motion`` ordering, so the heavy lifting (exp, Adjoint) is delegated to Pinocchio.
- Spatial (world-frame) velocities: ξ = ġ g⁻¹ (eq. 2.1).
- Wrenches are ordered (f, τ), dual to (v, ω).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from grasp_control.checks import vector

__all__ = ["skew", "unskew", "hat", "vee", "twist_exp", "adjoint", "spatial_velocity",
           "homogeneous", "inverse", "revolute_twist", "prismatic_twist"]


def _vec(a, n: int, what: str) -> np.ndarray:
    fn, _, name = what.partition(": ")          # what = "function: argument"
    return vector(a, n, fn, name)


def _se3(g, what: str = "g") -> np.ndarray:
    g = np.asarray(g, dtype=float)
    if g.shape != (4, 4):
        raise ValueError(f"{what}: expected a 4×4 homogeneous matrix, got shape {g.shape}")
    R = g[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-8) or np.linalg.det(R) < 0:
        raise ValueError(f"{what}: rotation block is not in SO(3)")
    return g


def skew(w) -> np.ndarray:
    """S(ω) ∈ so(3) with S(ω) q = ω × q (§2.1)."""
    return np.asarray(pin.skew(_vec(w, 3, "skew: w")))


def unskew(S) -> np.ndarray:
    """Inverse of :func:`skew` (checks skew-symmetry)."""
    S = np.asarray(S, dtype=float)
    if S.shape != (3, 3) or not np.allclose(S, -S.T, atol=1e-10):
        raise ValueError("unskew: S must be a 3×3 skew-symmetric matrix")
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def hat(xi) -> np.ndarray:
    """ξ̂ = (v, ω) ↦ the 4×4 matrix [[S(ω), v], [0, 0]] ∈ se(3)."""
    xi = _vec(xi, 6, "hat: xi")
    X = np.zeros((4, 4))
    X[:3, :3] = skew(xi[3:])
    X[:3, 3] = xi[:3]
    return X


def vee(X) -> np.ndarray:
    """Inverse of :func:`hat`: [[S(ω), v], [0, 0]] ↦ (v, ω)."""
    X = np.asarray(X, dtype=float)
    if X.shape != (4, 4) or np.any(np.abs(X[3]) > 1e-12):
        raise ValueError("vee: expected a 4×4 element of se(3) with a zero last row")
    return np.concatenate([X[:3, 3], unskew(X[:3, :3])])


def homogeneous(R, p) -> np.ndarray:
    """g = [[R, p], [0, 1]]."""
    g = np.eye(4)
    g[:3, :3] = np.asarray(R, dtype=float)
    g[:3, 3] = _vec(p, 3, "homogeneous: p")
    return _se3(g)


def inverse(g) -> np.ndarray:
    """g⁻¹ = [[Rᵀ, −Rᵀp], [0, 1]]."""
    g = _se3(g)
    R, p = g[:3, :3], g[:3, 3]
    return homogeneous(R.T, -R.T @ p)


def twist_exp(xi, theta: float = 1.0) -> np.ndarray:
    """e^{ξ̂ θ} ∈ SE(3) for twist coordinates ξ = (v, ω) (§2.4, p(θ) = e^{ξθ} p(0))."""
    xi = _vec(xi, 6, "twist_exp: xi")
    return np.asarray(pin.exp6(pin.Motion(xi * float(theta))).homogeneous)


def adjoint(g) -> np.ndarray:
    """Ad_g, the 6×6 map of twist coordinates (v, ω): Ad_g ξ = (g ξ̂ g⁻¹)^∨.

    Ad_g = [[R, S(p) R], [0, R]]."""
    g = _se3(g)
    return np.asarray(pin.SE3(g[:3, :3], g[:3, 3]).action)


def spatial_velocity(g, gdot) -> np.ndarray:
    """Twist coordinates of ξ = ġ g⁻¹ (eq. 2.1): the world-frame velocity (v, ω)."""
    g = _se3(g)
    gdot = np.asarray(gdot, dtype=float)
    if gdot.shape != (4, 4):
        raise ValueError(f"spatial_velocity: gdot must be 4×4, got {gdot.shape}")
    X = gdot @ inverse(g)
    X[3] = 0.0
    X[:3, :3] = 0.5 * (X[:3, :3] - X[:3, :3].T)  # remove round-off from the skew block
    return vee(X)


def revolute_twist(axis, point) -> np.ndarray:
    """Twist of a revolute joint about unit ``axis`` through ``point``: ξ = (−ω × q, ω) (eq. 2.17)."""
    w = _vec(axis, 3, "revolute_twist: axis")
    if abs(np.linalg.norm(w) - 1.0) > 1e-9:
        raise ValueError("revolute_twist: axis must be a unit vector")
    q = _vec(point, 3, "revolute_twist: point")
    return np.concatenate([-np.cross(w, q), w])


def prismatic_twist(direction) -> np.ndarray:
    """Twist of a prismatic joint along unit ``direction``: ξ = (v, 0) (§2.4)."""
    v = _vec(direction, 3, "prismatic_twist: direction")
    if abs(np.linalg.norm(v) - 1.0) > 1e-9:
        raise ValueError("prismatic_twist: direction must be a unit vector")
    return np.concatenate([v, np.zeros(3)])
