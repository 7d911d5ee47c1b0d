"""Rolling contact kinematics (Murray 1990, §2.3 and Appendix I of ch. 2; Montana 1988).

Two surfaces touch at a point: the object S_o and the finger S_f. Each is given by an orthogonal
chart c_i(α_i), α_i = (u_i, v_i), and the contact is described by the *contact coordinates*
η = (u_o, v_o, u_f, v_f, ψ). g = (R, p) ∈ SE(3) is the pose of the finger relative to the
object (finger coordinates → object coordinates). η and g are tied by the contact constraint

    R c_f(α_f) + p = c_o(α_o)                    (2.26, = 2.7)
    R n_f(α_f) = −n_o(α_o)                       (2.27, = 2.8)
    R ∂c_f/∂α_f M_f⁻¹ R_ψ = ∂c_o/∂α_o M_o⁻¹       (2.28, = 2.9)

and Montana's equations give η̇ from the relative twist (v, ω), (S(ω), v) = ġ g⁻¹ — expressed in
the *object* frame.

Conventions and what was checked against the thesis
-----------------------------------------------------
* **Normal.** n = (c_u × c_v)/‖c_u × c_v‖ always, so the normalised Gauss frame
  (x, y, z) = (c_u/‖c_u‖, c_v/‖c_v‖, n) is right-handed. This is needed, not a choice: (2.35)
  gives R = [x_o y_o z_o] R̄_ψ [x_f y_f z_f]ᵀ with det R̄_ψ = +1, so R ∈ SO(3) only if both
  frames have the same handedness. To use the other side of a surface, reparametrise it
  (:meth:`Surface.swapped` exchanges u and v). With this convention the thesis' sphere chart
  c_f = (ρ cos u cos v, −ρ cos u sin v, ρ sin u) has the *outward* normal n = c_f/ρ and
  K_f = diag(1/ρ, 1/ρ), M_f = diag(ρ, ρ cos u), T_f = [0, −tan(u)/ρ] exactly as printed on
  p. 2.3 ("Examples"); the plane c_o = (u, v, 0) has n_o = +e_z and K_o = 0, M_o = I, T_o = 0.
* **"Metric".** M = diag(‖c_u‖, ‖c_v‖) — the thesis' M is the diagonal of *norms*, i.e. the
  square root of the first fundamental form of an orthogonal chart, not the form itself.
* **Rolling velocity ω_t.** The appendix derivation (from 2.30) gives
  w_t = −M_o⁻ᵀ c_oαᵀ (n_o × ω) = [x_o y_o]ᵀ (ω × n_o). The body text (2.13) prints
  ω_t = [x_o y_o]ᵀ (n_o × ω), without the minus sign; with ω the relative twist of the finger
  w.r.t. the object that is the wrong sign (a sphere rolling on the plane about +e_y would
  move its contact point towards −e_x). We follow the appendix; the finite-difference tests of
  the constraint (2.26)–(2.28) confirm it.
* **The examples (2.15), (2.16)** are written in the components (ω₁, ω₂) of the rolling
  velocity in the *finger's* tangent frame: (ω₁, ω₂) = R_ψ w_t = [x_f y_f]ᵀ (n_f × Rᵀω), which
  is the body-text formula with the finger's frame and the finger-frame ω (Montana's form).
  With that reading every one of the ten printed equations follows from the general formula
  (2.13)/(2.37) — see ``test/test_rolling.py``. Read in object-frame components they cannot
  hold (2.13 gives α̇_o ∝ M_o⁻¹ ω_t when K_o + K̃_f is a multiple of I, not M_o⁻¹ R_ψ ω_t).
* **Sliding v_t.** v_t = [x_o y_o]ᵀ (v + ω × c_o) = M_o⁻ᵀ c_oαᵀ (−c_o × ω + v), the velocity of
  the finger's material point at the contact, in the tangent plane (appendix, after 2.33).
  The collected equations at the end of the appendix print
  α̇_o = M_o⁻¹ (K_o + K̃_f)⁻¹ (ω_t − K̃_f v_t); re-deriving from (2.29), (2.30) gives
  **+ K̃_f v_t** (eq. 2.34 carries the same sign slip; α̇_f's "− K_o v_t" (2.33) is right).
  Evidence: a sphere translating over a plane without rotating (ω = 0, v tangent) must drag its
  contact point on the plane along with it, α̇_o = v_t; the printed sign gives −v_t. Montana's
  and Murray–Li–Sastry's later form also has the opposite signs in the two equations. The
  finite-difference test of the constraint fails with the printed sign and passes with ours.
* **Spin.** (2.37) prints ψ̇ = ω_n + T_o M_o α̇_o + T_f M_f α̇_f with ω_n = z_oᵀ ω. The
  derivation's own first line is ω_n = y_fᵀ Rᵀ Ṙ x_f = (R y_f)·(ω × R x_f) = ω·(R x_f × R y_f)
  = ω·R z_f, and R z_f = R n_f = −n_o by (2.27); the printed "(R x_f)ᵀω = z_oᵀω" drops that
  minus sign. So ψ̇ = −z_oᵀω + T_o M_o α̇_o + T_f M_f α̇_f. Direct check: spinning the finger by
  θ about +n_o maps R ↦ Rot(n_o, θ) R, and (2.28) then forces ψ ↦ ψ − θ (R_ψ R_ψ' = Rot(ψ' − ψ)).
  The finite-difference test of (2.26)–(2.28) fits the coefficient of z_oᵀω as −1 to 1e-8.
  The no-slip form (2.13) omits the spin term because it assumes a soft-finger contact (no
  relative rotation about the normal). Here ``v=None`` means "pure rolling": v_t = 0, and the
  spin term −z_oᵀω is still included (it vanishes if ω has no normal component). Below,
  ω_n := z_oᵀω (the thesis' name), entering ψ̇ with a minus sign.

Numerical derivatives: a surface that does not provide ``c_alpha``, ``n_alpha`` or ``x_alpha``
analytically gets them from a five-point central difference with step ``step`` (chart units,
default 1e-3; truncation O(step⁴), round-off O(ε/step) per level) — see :class:`Surface`.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
from scipy.optimize import least_squares

from grasp_control.checks import vector
from grasp_control.errors import SingularityError

__all__ = ["Surface", "Plane", "Sphere", "ChartSurface", "R_psi", "R_psi_bar",
           "relative_curvature", "contact_frame_pose", "contact_residual",
           "contact_coordinates", "tangent_rates", "rolling_rates", "rolling_twist",
           "RollingRates", "LocalGeometry"]

_ORTHO_TOL = 1e-6     # |c_u·c_v| ≤ tol ‖c_u‖‖c_v‖
_REGULAR_TOL = 1e-12  # ‖c_u × c_v‖ > tol (absolute, in length² units of the chart)


def _vec(a, n: int, what: str) -> np.ndarray:
    fn, _, name = what.partition(": ")          # what = "function: argument"
    return vector(a, n, fn, name)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (np.cross is ~20× slower on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


class LocalGeometry(NamedTuple):
    """Everything §2.3 needs of a surface at one point α."""
    c: np.ndarray        # (3,) point
    c_alpha: np.ndarray  # (3, 2)
    M: np.ndarray        # (2, 2) diag(‖c_u‖, ‖c_v‖)
    F: np.ndarray        # (3, 3) Gauss frame [x y z]
    K: np.ndarray        # (2, 2) curvature
    T: np.ndarray        # (1, 2) torsion


def _d5(f: Callable[[np.ndarray], np.ndarray], alpha: np.ndarray, h: float) -> np.ndarray:
    """Five-point central difference of f: R² → R^k; returns (k, 2), columns ∂/∂u, ∂/∂v."""
    cols = []
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        cols.append((-f(alpha + 2 * e) + 8 * f(alpha + e) - 8 * f(alpha - e)
                     + f(alpha - 2 * e)) / (12.0 * h))
    return np.stack(cols, axis=-1)


class Surface:
    """An orthogonal chart c: U ⊂ R² → R³ of a surface (§2.3).

    Subclasses implement :meth:`_c` and may override :meth:`_c_alpha`, :meth:`_n_alpha` and
    :meth:`_x_alpha` with analytic derivatives; the defaults are five-point central
    differences with step ``self.step`` (chart units). :meth:`_domain_error` may return a
    message when α is outside the chart. Public methods validate α (shape (2,), finite, in the
    domain, chart orthogonal and regular there) and raise ``ValueError`` otherwise.

    Orientation: n = (c_u × c_v)/‖c_u × c_v‖, so (x, y, n) is right-handed (see module doc);
    flip a surface with :meth:`swapped`.
    """

    step: float = 1e-3
    name: str = "surface"

    # ---- to be provided by subclasses -------------------------------------------------
    def _c(self, alpha: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _c_alpha(self, alpha: np.ndarray) -> np.ndarray:
        return _d5(self._c, alpha, self.step)

    def _n_raw(self, alpha: np.ndarray) -> np.ndarray:
        ca = self._c_alpha(alpha)
        w = _cross(ca[:, 0], ca[:, 1])
        return w / np.linalg.norm(w)

    def _x_raw(self, alpha: np.ndarray) -> np.ndarray:
        cu = self._c_alpha(alpha)[:, 0]
        return cu / np.linalg.norm(cu)

    def _n_alpha(self, alpha: np.ndarray) -> np.ndarray:
        return _d5(self._n_raw, alpha, self.step)

    def _x_alpha(self, alpha: np.ndarray) -> np.ndarray:
        return _d5(self._x_raw, alpha, self.step)

    def _domain_error(self, alpha: np.ndarray) -> str | None:
        return None

    # ---- validation -------------------------------------------------------------------
    def _alpha(self, alpha, what: str) -> np.ndarray:
        a = _vec(alpha, 2, f"{self.name}.{what}: alpha")
        msg = self._domain_error(a)
        if msg:
            raise ValueError(f"{self.name}.{what}: alpha = ({a[0]:.6g}, {a[1]:.6g}) is outside "
                             f"the chart domain ({msg})")
        return a

    def _checked_c_alpha(self, a: np.ndarray, what: str) -> np.ndarray:
        ca = np.asarray(self._c_alpha(a), dtype=float)
        if ca.shape != (3, 2) or not np.all(np.isfinite(ca)):
            raise ValueError(f"{self.name}.{what}: c_alpha must be a finite 3×2 array at "
                             f"({a[0]:.6g}, {a[1]:.6g})")
        nu, nv = np.linalg.norm(ca, axis=0)
        if np.linalg.norm(_cross(ca[:, 0], ca[:, 1])) <= _REGULAR_TOL or nu == 0 or nv == 0:
            raise ValueError(f"{self.name}.{what}: chart not regular at (u, v) = "
                             f"({a[0]:.6g}, {a[1]:.6g}) (c_u × c_v = 0)")
        if abs(ca[:, 0] @ ca[:, 1]) > _ORTHO_TOL * nu * nv:
            raise ValueError(f"{self.name}.{what}: chart not orthogonal at (u, v) = "
                             f"({a[0]:.6g}, {a[1]:.6g}): |c_u·c_v|/(‖c_u‖‖c_v‖) = "
                             f"{abs(ca[:, 0] @ ca[:, 1]) / (nu * nv):.3g} > {_ORTHO_TOL:g}")
        return ca

    # ---- public API -------------------------------------------------------------------
    def c(self, alpha) -> np.ndarray:
        """The point c(α) ∈ R³."""
        a = self._alpha(alpha, "c")
        return np.asarray(self._c(a), dtype=float)

    def c_alpha(self, alpha) -> np.ndarray:
        """∂c/∂α = [c_u c_v] (3×2), checked orthogonal and regular."""
        a = self._alpha(alpha, "c_alpha")
        return self._checked_c_alpha(a, "c_alpha")

    def metric(self, alpha) -> np.ndarray:
        """M = diag(‖c_u‖, ‖c_v‖) (§2.3, after 2.9) — norms, not the first fundamental form."""
        return np.diag(np.linalg.norm(self.c_alpha(alpha), axis=0))

    def n(self, alpha) -> np.ndarray:
        """Unit normal n = (c_u × c_v)/‖c_u × c_v‖."""
        ca = self.c_alpha(alpha)
        w = _cross(ca[:, 0], ca[:, 1])
        return w / np.linalg.norm(w)

    def n_alpha(self, alpha) -> np.ndarray:
        """∂n/∂α (3×2)."""
        a = self._alpha(alpha, "n_alpha")
        self._checked_c_alpha(a, "n_alpha")
        return np.asarray(self._n_alpha(a), dtype=float)

    def x_alpha(self, alpha) -> np.ndarray:
        """∂x/∂α (3×2) of the first Gauss-frame vector x = c_u/‖c_u‖."""
        a = self._alpha(alpha, "x_alpha")
        self._checked_c_alpha(a, "x_alpha")
        return np.asarray(self._x_alpha(a), dtype=float)

    def frame(self, alpha) -> np.ndarray:
        """Normalised Gauss frame [x y z] = [∂c/∂α M⁻¹, n] (3×3, right-handed; §2.3)."""
        ca = self.c_alpha(alpha)
        E = ca / np.linalg.norm(ca, axis=0)
        z = _cross(ca[:, 0], ca[:, 1])
        return np.column_stack([E, z / np.linalg.norm(z)])

    def curvature(self, alpha) -> np.ndarray:
        """K = [x y]ᵀ ∂n/∂α M⁻¹ (2×2, the curvature form of 2.13)."""
        F = self.frame(alpha)
        M = self.metric(alpha)
        return F[:, :2].T @ self.n_alpha(alpha) @ np.diag(1.0 / np.diag(M))

    def torsion(self, alpha) -> np.ndarray:
        """T = yᵀ ∂x/∂α M⁻¹ (1×2, the torsion form of 2.13)."""
        F = self.frame(alpha)
        M = self.metric(alpha)
        return (F[:, 1] @ self.x_alpha(alpha) @ np.diag(1.0 / np.diag(M)))[None, :]

    def local(self, alpha) -> LocalGeometry:
        """c, ∂c/∂α, M, [x y z], K, T at α in one pass (∂c/∂α evaluated and checked once)."""
        a = self._alpha(alpha, "local")
        ca = self._checked_c_alpha(a, "local")
        norms = np.linalg.norm(ca, axis=0)
        z = _cross(ca[:, 0], ca[:, 1])
        F = np.column_stack([ca / norms, z / np.linalg.norm(z)])
        Minv = np.diag(1.0 / norms)
        K = F[:, :2].T @ np.asarray(self._n_alpha(a), dtype=float) @ Minv
        T = (F[:, 1] @ np.asarray(self._x_alpha(a), dtype=float) @ Minv)[None, :]
        return LocalGeometry(np.asarray(self._c(a), dtype=float), ca, np.diag(norms), F, K, T)

    def swapped(self) -> "ChartSurface":
        """The same surface with u and v exchanged, c'(u, v) = c(v, u): its normal is −n."""
        base = self

        def c(a):
            return base._c(a[::-1])

        def c_alpha(a):
            return base._c_alpha(a[::-1])[:, ::-1]

        def n_alpha(a):
            return -base._n_alpha(a[::-1])[:, ::-1]

        def domain(a):
            return base._domain_error(a[::-1])

        return ChartSurface(c, c_alpha=c_alpha, n_alpha=n_alpha, domain=domain,
                            step=self.step, name=f"{self.name}.swapped")


class Plane(Surface):
    """The plane z = 0 with the thesis' chart c_o(u, v) = (u, v, 0) (§2.3 "Examples").

    n = +e_z, M = I, K = 0, T = 0."""

    name = "Plane"

    def _c(self, a):
        return np.array([a[0], a[1], 0.0])

    def _c_alpha(self, a):
        return np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])

    def _n_alpha(self, a):
        return np.zeros((3, 2))

    def _x_alpha(self, a):
        return np.zeros((3, 2))


class Sphere(Surface):
    """Sphere of radius ρ centred at the origin, thesis chart (§2.3 "Examples")

        c(u, v) = (ρ cos u cos v, −ρ cos u sin v, ρ sin u),   −π/2 < u < π/2,

    with analytic derivatives. Its normal c_u × c_v/‖·‖ = c/ρ is outward, giving
    K = diag(1/ρ, 1/ρ), M = diag(ρ, ρ cos u), T = [0, −tan(u)/ρ]."""

    name = "Sphere"

    def __init__(self, radius: float = 1.0):
        r = float(radius)
        if not np.isfinite(r) or r <= 0:
            raise ValueError(f"Sphere: radius must be finite and > 0, got {radius!r}")
        self.radius = r
        self.step = 1e-3

    def _domain_error(self, a):
        if not abs(a[0]) < np.pi / 2:
            return "the thesis' sphere chart needs −π/2 < u < π/2"
        return None

    def _c(self, a):
        u, v = a
        return self.radius * np.array([np.cos(u) * np.cos(v), -np.cos(u) * np.sin(v), np.sin(u)])

    def _c_alpha(self, a):
        u, v = a
        r = self.radius
        return r * np.array([[-np.sin(u) * np.cos(v), -np.cos(u) * np.sin(v)],
                             [np.sin(u) * np.sin(v), -np.cos(u) * np.cos(v)],
                             [np.cos(u), 0.0]])

    def _n_alpha(self, a):
        return self._c_alpha(a) / self.radius

    def _x_alpha(self, a):
        u, v = a
        return np.array([[-np.cos(u) * np.cos(v), np.sin(u) * np.sin(v)],
                         [np.cos(u) * np.sin(v), np.sin(u) * np.cos(v)],
                         [-np.sin(u), 0.0]])


class ChartSurface(Surface):
    """A surface from a user chart ``c(alpha) -> (3,)``, optionally with analytic
    ``c_alpha(alpha) -> (3, 2)``, ``n_alpha``, ``x_alpha``; missing derivatives are computed
    numerically (five-point central differences, step ``step`` in chart units). ``domain`` may
    be a callable returning an error message (or None) for α outside the chart."""

    def __init__(self, c, c_alpha=None, n_alpha=None, x_alpha=None, *, step: float = 1e-3,
                 domain=None, name: str = "ChartSurface"):
        if not callable(c):
            raise ValueError("ChartSurface: c must be callable alpha -> (3,)")
        step = float(step)
        if not np.isfinite(step) or step <= 0:
            raise ValueError(f"ChartSurface: step must be finite and > 0, got {step!r}")
        self.step = step
        self.name = name
        self._user_c = c
        self._user = {"c_alpha": c_alpha, "n_alpha": n_alpha, "x_alpha": x_alpha}
        self._user_domain = domain

    def _c(self, a):
        out = np.asarray(self._user_c(np.asarray(a, dtype=float)), dtype=float)
        if out.shape != (3,):
            raise ValueError(f"{self.name}: c(alpha) must return shape (3,), got {out.shape}")
        return out

    def _c_alpha(self, a):
        f = self._user["c_alpha"]
        return Surface._c_alpha(self, a) if f is None else np.asarray(f(a), dtype=float)

    def _n_alpha(self, a):
        f = self._user["n_alpha"]
        return Surface._n_alpha(self, a) if f is None else np.asarray(f(a), dtype=float)

    def _x_alpha(self, a):
        f = self._user["x_alpha"]
        return Surface._x_alpha(self, a) if f is None else np.asarray(f(a), dtype=float)

    def _domain_error(self, a):
        return None if self._user_domain is None else self._user_domain(a)


# ---------------------------------------------------------------------------------------
def R_psi(psi: float) -> np.ndarray:
    """R_ψ = [[cos ψ, −sin ψ], [−sin ψ, −cos ψ]] (eq. 2.9): reflect y, rotate by ψ.
    R_ψ = R_ψᵀ = R_ψ⁻¹."""
    psi = float(psi)
    if not np.isfinite(psi):
        raise ValueError("R_psi: psi must be finite")
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s], [-s, -c]])


def R_psi_bar(psi: float) -> np.ndarray:
    """R̄_ψ = diag(R_ψ, −1) (3×3, eq. 2.35); a rotation, R̄_ψ² = I."""
    Rb = -np.eye(3)
    Rb[:2, :2] = R_psi(psi)
    return Rb


class _Geom(NamedTuple):
    co: np.ndarray
    cf: np.ndarray
    Fo: np.ndarray
    Ff: np.ndarray
    Mo: np.ndarray
    Mf: np.ndarray
    Ko: np.ndarray
    Kf: np.ndarray
    To: np.ndarray
    Tf: np.ndarray
    Rpsi: np.ndarray


def _check_surfaces(obj, finger, what):
    for s, nm in ((obj, "obj"), (finger, "finger")):
        if not isinstance(s, Surface):
            raise ValueError(f"{what}: {nm} must be a Surface, got {type(s).__name__}")


def _geom(obj, finger, eta, what) -> _Geom:
    _check_surfaces(obj, finger, what)
    eta = _vec(eta, 5, f"{what}: eta = (u_o, v_o, u_f, v_f, psi)")
    o, f = obj.local(eta[:2]), finger.local(eta[2:4])
    return _Geom(o.c, f.c, o.F, f.F, o.M, f.M, o.K, f.K, o.T, f.T, R_psi(eta[4]))


def _relative_curvature(G: _Geom, what: str) -> np.ndarray:
    Krel = G.Ko + G.Rpsi @ G.Kf @ G.Rpsi
    s = np.linalg.svd(Krel, compute_uv=False)
    # scale: the curvatures being added (a sum that cancels to round-off is singular too)
    scale = max(np.linalg.norm(G.Ko, 2), np.linalg.norm(G.Kf, 2))
    if not np.all(np.isfinite(s)) or s[-1] <= 1e-10 * scale:
        raise SingularityError(f"{what}: relative curvature K_o + K̃_f is singular "
                               f"(singular values {s[0]:.3g}, {s[-1]:.3g}); η ↔ g is not a "
                               f"local bijection here (Theorem 2.1)")
    return Krel


def _pose_geom(obj, finger, eta, what):
    """Only what (2.26)–(2.28) need: points and Gauss frames (no curvature)."""
    _check_surfaces(obj, finger, what)
    eta = _vec(eta, 5, f"{what}: eta = (u_o, v_o, u_f, v_f, psi)")
    ao, af = eta[:2], eta[2:4]
    return obj.c(ao), finger.c(af), obj.frame(ao), finger.frame(af), eta[4]


def relative_curvature(obj: Surface, finger: Surface, eta) -> np.ndarray:
    """K_o + K̃_f with K̃_f = R_ψ K_f R_ψ (2.13, Montana's relative curvature).

    Raises SingularityError if it is singular (Theorem 2.1: then η is not a local function of g).
    """
    return _relative_curvature(_geom(obj, finger, eta, "relative_curvature"),
                               "relative_curvature")


def contact_frame_pose(obj: Surface, finger: Surface, eta) -> np.ndarray:
    """The relative pose g = (R, p) of the finger w.r.t. the object (4×4) for contact
    coordinates η, solving (2.26)–(2.28): R = [x_o y_o z_o] R̄_ψ [x_f y_f z_f]ᵀ (2.35),
    p = c_o(α_o) − R c_f(α_f)."""
    co, cf, Fo, Ff, psi = _pose_geom(obj, finger, eta, "contact_frame_pose")
    R = Fo @ R_psi_bar(psi) @ Ff.T
    g = np.eye(4)
    g[:3, :3] = R
    g[:3, 3] = co - R @ cf
    return g


def _pose(g, what):
    g = np.asarray(g, dtype=float)
    if g.shape != (4, 4) or not np.all(np.isfinite(g)):
        raise ValueError(f"{what}: g must be a finite 4×4 homogeneous matrix, got shape {g.shape}")
    R = g[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-8) or np.linalg.det(R) < 0:
        raise ValueError(f"{what}: rotation block of g is not in SO(3)")
    return R, g[:3, 3]


def contact_residual(obj: Surface, finger: Surface, eta, g) -> np.ndarray:
    """Residual (12,) of the contact constraint (2.26)–(2.28) at (η, g):
    [R c_f + p − c_o (3), R n_f + n_o (3), vec(R [x_f y_f] R_ψ − [x_o y_o]) (6)]."""
    co, cf, Fo, Ff, psi = _pose_geom(obj, finger, eta, "contact_residual")
    R, p = _pose(g, "contact_residual")
    return np.concatenate([R @ cf + p - co, R @ Ff[:, 2] + Fo[:, 2],
                           (R @ Ff[:, :2] @ R_psi(psi) - Fo[:, :2]).ravel()])


def contact_coordinates(obj: Surface, finger: Surface, g, eta0, tol: float = 1e-8) -> np.ndarray:
    """Contact coordinates η of the relative pose g, near the guess η₀ (inverse of
    :func:`contact_frame_pose`; Theorem 2.1). Solves (2.26)–(2.28) by scipy least squares;
    raises ValueError if the surfaces do not touch at g (residual norm > tol)."""
    _pose(g, "contact_coordinates")
    eta0 = _vec(eta0, 5, "contact_coordinates: eta0")
    # solve for the offset δ = η − η₀ from δ = 0: MINPACK's difference step is relative to
    # |x| (sqrt(eps)·|x|), which breaks down for tiny but nonzero guesses such as ψ₀ = 1e-39
    sol = least_squares(lambda d: contact_residual(obj, finger, eta0 + d, g), np.zeros(5),
                        method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    r = np.linalg.norm(sol.fun)
    if not np.isfinite(r) or r > tol:
        raise ValueError(f"contact_coordinates: g is not a contact configuration near eta0 "
                         f"(constraint residual {r:.3g} > {tol:g})")
    eta = eta0 + sol.x
    eta[4] = np.mod(eta[4], 2 * np.pi)
    return eta


class RollingRates(NamedTuple):
    """η̇ split as in (2.33), (2.34), (2.37)."""
    alpha_o_dot: np.ndarray   # (2,)
    alpha_f_dot: np.ndarray   # (2,)
    psi_dot: float

    def as_vector(self) -> np.ndarray:
        """η̇ = (u̇_o, v̇_o, u̇_f, v̇_f, ψ̇)."""
        return np.concatenate([self.alpha_o_dot, self.alpha_f_dot, [self.psi_dot]])


def _rates(G: _Geom, w_t, v_t, w_n, what) -> RollingRates:
    Krel = _relative_curvature(G, what)
    Kf_t = G.Rpsi @ G.Kf @ G.Rpsi
    a = np.linalg.solve(Krel, w_t + Kf_t @ v_t)          # M_o α̇_o  (2.34, sign corrected)
    b = G.Rpsi @ np.linalg.solve(Krel, w_t - G.Ko @ v_t)  # M_f α̇_f  (2.33)
    ao_dot = a / np.diag(G.Mo)
    af_dot = b / np.diag(G.Mf)
    psi_dot = float(-w_n + G.To[0] @ a + G.Tf[0] @ b)    # (2.37), sign of ω_n corrected
    return RollingRates(ao_dot, af_dot, psi_dot)


def tangent_rates(obj: Surface, finger: Surface, eta, w_t, v_t=(0.0, 0.0),
                  w_n: float = 0.0) -> RollingRates:
    """Montana's equations in terms of the projected relative velocities (2.33, 2.34, 2.37):

        α̇_o = M_o⁻¹ (K_o + K̃_f)⁻¹ (w_t + K̃_f v_t)
        α̇_f = M_f⁻¹ R_ψ (K_o + K̃_f)⁻¹ (w_t − K_o v_t)
        ψ̇  = −w_n + T_o M_o α̇_o + T_f M_f α̇_f

    w_t = [x_o y_o]ᵀ(ω × n_o) (rolling), v_t = [x_o y_o]ᵀ(v + ω × c_o) (sliding), w_n = z_oᵀω
    (spin), all in the object's Gauss frame at the contact. With v_t = 0 and w_n = 0 this is
    the soft-finger form (2.13). See the module docstring for the three sign corrections
    (w_t, the K̃_f v_t term, the ω_n term)."""
    G = _geom(obj, finger, eta, "tangent_rates")
    w_t = _vec(w_t, 2, "tangent_rates: w_t")
    v_t = _vec(v_t, 2, "tangent_rates: v_t")
    w_n = float(w_n)
    if not np.isfinite(w_n):
        raise ValueError("tangent_rates: w_n must be finite")
    return _rates(G, w_t, v_t, w_n, "tangent_rates")


def rolling_rates(obj_surface: Surface, finger_surface: Surface, eta, omega, v=None,
                  normal_tol: float | None = 1e-8) -> RollingRates:
    """η̇ from the relative twist of the finger w.r.t. the object (Appendix I of ch. 2).

    ``omega``, ``v``: (S(ω), v) = ġ g⁻¹ for g the pose of the finger relative to the object,
    both in object coordinates. w_t = [x_o y_o]ᵀ(ω × n_o), ω_n = z_oᵀω,
    v_t = [x_o y_o]ᵀ(−c_o × ω + v), and (:func:`tangent_rates`)
    α̇_o = M_o⁻¹(K_o+K̃_f)⁻¹(w_t + K̃_f v_t), α̇_f = M_f⁻¹R_ψ(K_o+K̃_f)⁻¹(w_t − K_o v_t),
    ψ̇ = −ω_n + T_o M_o α̇_o + T_f M_f α̇_f (2.33, 2.34, 2.37 with the sign corrections of the
    module docstring). ``v=None`` means pure rolling (v_t = 0; the spin term is kept).
    If v is given, the contact must be maintained: the normal separation rate
    n_oᵀ(v + ω × c_o) must be ≤ ``normal_tol``·(1 + ‖v‖ + ‖ω‖‖c_o‖) (None disables the check).
    Returns a :class:`RollingRates`. Raises SingularityError if K_o + K̃_f is singular."""
    what = "rolling_rates"
    G = _geom(obj_surface, finger_surface, eta, what)
    omega = _vec(omega, 3, f"{what}: omega")
    n_o = G.Fo[:, 2]
    E_o = G.Fo[:, :2]
    w_t = E_o.T @ _cross(omega, n_o)
    w_n = float(n_o @ omega)
    if v is None:
        v_t = np.zeros(2)
    else:
        v = _vec(v, 3, f"{what}: v")
        V = v + _cross(omega, G.co)
        sep = float(n_o @ V)
        if normal_tol is not None and abs(sep) > normal_tol * (
                1.0 + np.linalg.norm(v) + np.linalg.norm(omega) * np.linalg.norm(G.co)):
            raise ValueError(f"{what}: the twist separates the surfaces: normal velocity of "
                             f"the contact n_o·(v + ω × c_o) = {sep:.3g} ≠ 0")
        v_t = E_o.T @ V
    return _rates(G, w_t, v_t, w_n, what)


def rolling_twist(obj: Surface, eta, w_t, w_n: float = 0.0, v_t=(0.0, 0.0)) -> np.ndarray:
    """A relative twist (v, ω) (6,) of the finger w.r.t. the object, in object coordinates,
    that produces the given rolling w_t, spin w_n and sliding v_t at the contact c_o(α_o)
    (the inverse of the projections in :func:`rolling_rates`, with no normal velocity):
    ω = n_o × E_o w_t + w_n n_o, v = E_o v_t − ω × c_o."""
    if not isinstance(obj, Surface):
        raise ValueError(f"rolling_twist: obj must be a Surface, got {type(obj).__name__}")
    eta = _vec(eta, 5, "rolling_twist: eta")
    w_t = _vec(w_t, 2, "rolling_twist: w_t")
    v_t = _vec(v_t, 2, "rolling_twist: v_t")
    F = obj.frame(eta[:2])
    c_o = obj.c(eta[:2])
    omega = np.cross(F[:, 2], F[:, :2] @ w_t) + float(w_n) * F[:, 2]
    v = F[:, :2] @ v_t - np.cross(omega, c_o)
    return np.concatenate([v, omega])
