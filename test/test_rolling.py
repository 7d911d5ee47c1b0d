"""Tests of grasp_control.mechanics.rolling (Murray 1990 §2.3, App. I of ch. 2).

Oracles: the thesis' closed forms (K, M, T of the plane and sphere, p. "Examples"; eqs. 2.15,
2.16), hand-derived closed forms of a torus, finite differences of the contact constraint
(2.26)–(2.28) re-solved with scipy least squares (a residual written here, not the library's),
and an independent geometric description of a sphere rolling on a plane.
"""
import numpy as np
import pytest
from hypothesis import Phase, given, settings, strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from grasp_control.errors import SingularityError
from grasp_control.mechanics.rigid import skew, twist_exp, unskew
from grasp_control.mechanics.rolling import (
    ChartSurface, Plane, R_psi, RollingRates, Sphere, contact_coordinates, contact_frame_pose,
    contact_residual, relative_curvature, rolling_rates, rolling_twist, tangent_rates)

SETTINGS = settings(max_examples=40, deadline=None)
# the finite-difference examples cost ~10-50 ms each: report a failure as found, no shrinking
NO_SHRINK = (Phase.explicit, Phase.reuse, Phase.generate)
angle_u = st.floats(-1.3, 1.3)
angle_v = st.floats(-3.0, 3.0)
psi_s = st.floats(0.0, 2 * np.pi)
radius = st.floats(0.05, 3.0)
comp = st.floats(-2.0, 2.0)


def sphere_chart(rho):
    def c(a):
        u, v = a
        return rho * np.array([np.cos(u) * np.cos(v), -np.cos(u) * np.sin(v), np.sin(u)])
    return c


def torus_chart(Rt, rt):
    """Torus with the sphere-like chart (outward normal on c_u × c_v); Rt = 0 is the sphere."""
    def c(a):
        u, v = a
        w = Rt + rt * np.cos(u)
        return np.array([w * np.cos(v), -w * np.sin(v), rt * np.sin(u)])
    return c


def torus_closed_form(Rt, rt, u):
    w = Rt + rt * np.cos(u)
    return (np.diag([1 / rt, np.cos(u) / w]), np.diag([rt, w]), np.array([[0.0, -np.sin(u) / w]]))


# ---------------------------------------------------------------------------------------
# 1. curvature, metric, torsion
@SETTINGS
@given(u=st.floats(-50, 50), v=st.floats(-50, 50))
def test_plane_closed_forms(u, v):
    P = Plane()
    a = (u, v)
    np.testing.assert_allclose(P.c(a), [u, v, 0.0])
    np.testing.assert_allclose(P.n(a), [0, 0, 1.0])
    np.testing.assert_allclose(P.metric(a), np.eye(2))
    np.testing.assert_allclose(P.curvature(a), np.zeros((2, 2)))
    np.testing.assert_allclose(P.torsion(a), np.zeros((1, 2)))


@SETTINGS
@given(rho=radius, u=angle_u, v=angle_v)
def test_sphere_closed_forms(rho, u, v):
    S = Sphere(rho)
    a = (u, v)
    c = S.c(a)
    assert abs(np.linalg.norm(c) - rho) < 1e-12 * rho
    np.testing.assert_allclose(S.n(a), c / rho, atol=1e-12)       # outward
    np.testing.assert_allclose(S.metric(a), np.diag([rho, rho * np.cos(u)]), rtol=1e-12)
    np.testing.assert_allclose(S.curvature(a), np.eye(2) / rho, rtol=1e-10, atol=1e-10 / rho)
    np.testing.assert_allclose(S.torsion(a), [[0.0, -np.tan(u) / rho]], atol=1e-10 / rho)
    F = S.frame(a)
    np.testing.assert_allclose(F.T @ F, np.eye(3), atol=1e-12)
    assert np.linalg.det(F) > 0


@SETTINGS
@given(rho=st.floats(0.2, 3.0), u=angle_u, v=angle_v)
def test_numeric_chart_matches_analytic_sphere(rho, u, v):
    S, N = Sphere(rho), ChartSurface(sphere_chart(rho))
    a = (u, v)
    np.testing.assert_allclose(N.c_alpha(a), S.c_alpha(a), atol=1e-10 * rho)
    np.testing.assert_allclose(N.n_alpha(a), S.n_alpha(a), atol=1e-8)
    np.testing.assert_allclose(N.metric(a), S.metric(a), atol=1e-10 * rho)
    np.testing.assert_allclose(N.curvature(a), S.curvature(a), atol=1e-7 / rho)
    np.testing.assert_allclose(N.torsion(a), S.torsion(a), atol=1e-7 / rho)


@SETTINGS
@given(Rt=st.floats(0.5, 2.0), rt=st.floats(0.1, 0.4), u=st.floats(-3.0, 3.0), v=angle_v)
def test_numeric_torus_matches_closed_form(Rt, rt, u, v):
    T = ChartSurface(torus_chart(Rt, rt))
    K, M, Tt = torus_closed_form(Rt, rt, u)
    np.testing.assert_allclose(T.metric((u, v)), M, atol=1e-10)
    np.testing.assert_allclose(T.curvature((u, v)), K, atol=1e-6)
    np.testing.assert_allclose(T.torsion((u, v)), Tt, atol=1e-6)


def test_swapped_surface_flips_normal_and_curvature():
    S = Sphere(0.7)
    W = S.swapped()
    a = (0.3, -0.4)
    np.testing.assert_allclose(W.n(a[::-1]), -S.n(a), atol=1e-12)
    np.testing.assert_allclose(W.curvature(a[::-1]), -np.eye(2) / 0.7, atol=1e-7)
    assert np.linalg.det(W.frame(a[::-1])) > 0


def test_R_psi_properties():
    for psi in np.linspace(0, 2 * np.pi, 7):
        R = R_psi(psi)
        np.testing.assert_allclose(R, R.T)
        np.testing.assert_allclose(R @ R, np.eye(2), atol=1e-15)
        assert np.isclose(np.linalg.det(R), -1.0)


# ---------------------------------------------------------------------------------------
# 2. the thesis' examples (2.15), (2.16)
def _omega_for_finger_components(obj, fin, eta, w_f):
    """(ω₁, ω₂) are read in the finger's tangent frame: w_t = R_ψ (ω₁, ω₂) in the object's."""
    return rolling_twist(obj, eta, R_psi(eta[4]) @ w_f)[3:]


@SETTINGS
@given(uo=st.floats(-5, 5), vo=st.floats(-5, 5), uf=angle_u, vf=angle_v, psi=psi_s,
       rho=radius, w1=comp, w2=comp)
def test_eq_2_15_sphere_on_plane(uo, vo, uf, vf, psi, rho, w1, w2):
    eta = np.array([uo, vo, uf, vf, psi])
    obj, fin = Plane(), Sphere(rho)
    omega = _omega_for_finger_components(obj, fin, eta, np.array([w1, w2]))
    r = rolling_rates(obj, fin, eta, omega)
    c, s = np.cos(psi), np.sin(psi)
    expected = [rho * c * w1 - rho * s * w2,          # u̇_o
                -rho * s * w1 - rho * c * w2,         # v̇_o
                w1,                                   # u̇_f
                w2 / np.cos(uf),                      # v̇_f
                -np.tan(uf) * w2]                     # ψ̇
    np.testing.assert_allclose(r.as_vector(), expected, atol=1e-9 * (1 + rho) / np.cos(uf))
    # the reading of (ω₁, ω₂): the body-text formula with the finger's frame and Rᵀω
    g = contact_frame_pose(obj, fin, eta)
    Ff = fin.frame(eta[2:4])
    np.testing.assert_allclose(Ff[:, :2].T @ np.cross(Ff[:, 2], g[:3, :3].T @ omega),
                               [w1, w2], atol=1e-12)


@SETTINGS
@given(uo=angle_u, vo=angle_v, uf=angle_u, vf=angle_v, psi=psi_s, rho=radius, w1=comp, w2=comp)
def test_eq_2_16_sphere_on_unit_sphere(uo, vo, uf, vf, psi, rho, w1, w2):
    eta = np.array([uo, vo, uf, vf, psi])
    obj, fin = Sphere(1.0), Sphere(rho)
    omega = _omega_for_finger_components(obj, fin, eta, np.array([w1, w2]))
    r = rolling_rates(obj, fin, eta, omega)
    c, s, k = np.cos(psi), np.sin(psi), rho / (1 + rho)
    expected = [k * c * w1 - k * s * w2,
                -k * s / np.cos(uo) * w1 - k * c / np.cos(uo) * w2,
                w1 / (1 + rho),
                w2 / ((1 + rho) * np.cos(uf)),
                k * s * np.tan(uo) * w1 + k * (c * np.tan(uo) - np.tan(uf) / rho) * w2]
    np.testing.assert_allclose(r.as_vector(), expected,
                               atol=1e-9 / (np.cos(uo) * np.cos(uf)))
    # same through tangent_rates with the object-frame rolling velocity
    r2 = tangent_rates(obj, fin, eta, R_psi(psi) @ [w1, w2])
    np.testing.assert_allclose(r2.as_vector(), r.as_vector(), atol=1e-12)


def test_examples_cannot_be_object_frame_components():
    """Evidence for the reading above: with (ω₁, ω₂) = w_t in object coordinates (2.15) fails."""
    eta = np.array([0.1, 0.2, 0.3, 0.4, 1.0])
    obj, fin = Plane(), Sphere(0.5)
    r = tangent_rates(obj, fin, eta, [1.0, 0.0])
    assert abs(r.alpha_f_dot[0] - 1.0) > 0.1      # (2.15) would say u̇_f = ω₁ = 1


# ---------------------------------------------------------------------------------------
# 3. Montana's equations against finite differences of (2.26)–(2.28)
def _residual(obj, fin, eta, g):
    """(2.26)–(2.28) written from c, ∂c/∂α and n only (independent of the library's)."""
    R, p = g[:3, :3], g[:3, 3]
    ao, af, psi = eta[:2], eta[2:4], eta[4]
    Eo = obj.c_alpha(ao) / np.linalg.norm(obj.c_alpha(ao), axis=0)
    Ef = fin.c_alpha(af) / np.linalg.norm(fin.c_alpha(af), axis=0)
    c, s = np.cos(psi), np.sin(psi)
    Rpsi = np.array([[c, -s], [-s, -c]])
    return np.concatenate([R @ fin.c(af) + p - obj.c(ao), R @ fin.n(af) + obj.n(ao),
                           (R @ Ef @ Rpsi - Eo).ravel()])


def _solve_eta(obj, fin, g, eta0):
    # unknown: the offset from eta0, started at 0 (MINPACK's difference step is relative
    # to |x| and degenerates for a tiny nonzero start such as psi = 1e-39)
    sol = least_squares(lambda d: _residual(obj, fin, eta0 + d, g), np.zeros(5), method="lm",
                        xtol=1e-15, ftol=1e-15, gtol=1e-15)
    return eta0 + sol.x, np.linalg.norm(sol.fun)


PAIRS = {
    "sphere_on_plane": lambda: (Plane(), Sphere(0.3)),
    "sphere_on_sphere": lambda: (Sphere(1.0), Sphere(0.4)),
    "torus_on_sphere": lambda: (Sphere(0.8), ChartSurface(torus_chart(0.6, 0.2))),
    "sphere_on_torus": lambda: (ChartSurface(torus_chart(1.0, 0.3)), Sphere(0.25)),
    "sphere_inside_sphere": lambda: (Sphere(1.0).swapped(), Sphere(0.4)),
}


def _fd_rates(obj, fin, eta, xi, dt=3e-5):
    g0 = contact_frame_pose(obj, fin, eta)
    assert np.linalg.norm(_residual(obj, fin, eta, g0)) < 1e-12
    ep, rp = _solve_eta(obj, fin, twist_exp(xi, dt) @ g0, eta)
    em, rm = _solve_eta(obj, fin, twist_exp(xi, -dt) @ g0, eta)
    # the constant twist keeps contact to first order only: residual O(dt²)
    assert rp < 1e-6 and rm < 1e-6
    d = (ep - em) / (2 * dt)
    d[4] = np.angle(np.exp(1j * (ep[4] - em[4]))) / (2 * dt)
    return d


@pytest.mark.parametrize("pair", sorted(PAIRS))
@settings(max_examples=15, deadline=None, phases=NO_SHRINK)
@given(data=st.data())
def test_rates_match_constraint_finite_differences(pair, data):
    obj, fin = PAIRS[pair]()
    u = st.floats(-0.9, 0.9)
    eta = np.array([data.draw(u), data.draw(u), data.draw(u), data.draw(u), data.draw(psi_s)])
    omega = np.array([data.draw(comp) for _ in range(3)])
    v = np.array([data.draw(comp) for _ in range(3)])
    sliding = data.draw(st.booleans())
    c_o, n_o = obj.c(eta[:2]), obj.n(eta[:2])
    if sliding:       # any v keeping the normal separation rate zero
        v = v - n_o * (n_o @ (v + np.cross(omega, c_o)))
    else:             # pure rolling (with spin): the contact material point does not move
        v = -np.cross(omega, c_o)
    r = rolling_rates(obj, fin, eta, omega, v if sliding else None)
    assert isinstance(r, RollingRates)
    fd = _fd_rates(obj, fin, eta, np.concatenate([v, omega]))
    np.testing.assert_allclose(r.as_vector(), fd, atol=1e-6 * (1 + np.abs(fd).max()))
    if not sliding:    # passing v explicitly gives the same answer
        np.testing.assert_allclose(rolling_rates(obj, fin, eta, omega, v).as_vector(),
                                   r.as_vector(), atol=1e-12)


def test_printed_signs_disagree_with_finite_differences():
    """The collected equations print α̇_o = M_o⁻¹(K_o+K̃_f)⁻¹(ω_t − K̃_f v_t) and ψ̇ = ω_n + ...,
    ω_n = z_oᵀω. Finite differences of the constraint say + K̃_f v_t and −z_oᵀω."""
    obj, fin = Plane(), Sphere(0.3)
    eta = np.array([0.1, -0.2, 0.3, 0.5, 0.7])
    # pure translation along the plane: contact point on the plane moves with the finger
    xi = np.array([0.4, -0.3, 0.0, 0.0, 0.0, 0.0])
    fd = _fd_rates(obj, fin, eta, xi)
    np.testing.assert_allclose(fd[:2], [0.4, -0.3], atol=1e-7)
    np.testing.assert_allclose(rolling_rates(obj, fin, eta, xi[3:], xi[:3]).as_vector(), fd,
                               atol=1e-7)
    # pure spin about +n_o through the contact: ψ decreases
    c_o = obj.c(eta[:2])
    xi = np.concatenate([-np.cross([0, 0, 1.0], c_o), [0, 0, 1.0]])
    fd = _fd_rates(obj, fin, eta, xi)
    np.testing.assert_allclose(fd, [0, 0, 0, 0, -1.0], atol=1e-7)
    np.testing.assert_allclose(rolling_rates(obj, fin, eta, xi[3:]).as_vector(), fd, atol=1e-7)


@SETTINGS
@given(uo=angle_u, vo=angle_v, uf=angle_u, vf=angle_v, psi=psi_s)
def test_pose_and_contact_coordinates_round_trip(uo, vo, uf, vf, psi):
    obj, fin = Sphere(1.0), Sphere(0.4)
    eta = np.array([uo, vo, uf, vf, psi])
    g = contact_frame_pose(obj, fin, eta)
    np.testing.assert_allclose(g[:3, :3].T @ g[:3, :3], np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(g[:3, :3]), 1.0)
    assert np.linalg.norm(contact_residual(obj, fin, eta, g)) < 1e-12
    guess = eta + 0.01 * np.array([1, -1, 1, 1, -1])
    e = contact_coordinates(obj, fin, g, guess)
    np.testing.assert_allclose(e[:4], eta[:4], atol=1e-9)
    assert abs(np.angle(np.exp(1j * (e[4] - eta[4])))) < 1e-9


# ---------------------------------------------------------------------------------------
# 4. a sphere rolling on a plane, integrated, against the geometry of g
def test_sphere_rolling_on_plane_integration():
    rho = 0.25
    obj, fin = Plane(), Sphere(rho)
    eta0 = np.array([0.1, -0.2, 0.3, 0.4, 0.9])
    g0 = contact_frame_pose(obj, fin, eta0)
    np.testing.assert_allclose(g0[:3, 3], [0.1, -0.2, rho], atol=1e-14)  # centre above contact

    def w_t(t):
        return np.array([np.cos(t), 0.5 * np.sin(2 * t)])

    def omega_of(t):
        """Pure rolling on z = 0 with rolling velocity w_t = [x y]ᵀ(ω × e_z): ω = (−w₂, w₁, 0)."""
        w = w_t(t)
        return np.array([-w[1], w[0], 0.0])

    def rhs(t, y):
        R, p, eta = y[:9].reshape(3, 3), y[9:12], y[12:]
        om = omega_of(t)
        contact = np.array([p[0], p[1], 0.0])        # projection of the centre onto the plane
        v = -np.cross(om, contact)                    # material point at the contact at rest
        Rdot = skew(om) @ R
        pdot = np.cross(om, p) + v
        eta_dot = rolling_rates(obj, fin, eta, om).as_vector()
        return np.concatenate([Rdot.ravel(), pdot, eta_dot])

    y0 = np.concatenate([g0[:3, :3].ravel(), g0[:3, 3], eta0])
    T = 4.0
    sol = solve_ivp(rhs, (0, T), y0, method="DOP853", rtol=1e-11, atol=1e-12,
                    dense_output=True)
    assert sol.success
    worst = {"contact": 0.0, "finger_point": 0.0, "height": 0.0, "residual": 0.0,
             "slip": 0.0, "spin": 0.0}
    h = 1e-4
    for t in np.linspace(0.1, T - 0.1, 40):
        y = sol.sol(t)
        R, p, eta = y[:9].reshape(3, 3), y[9:12], y[12:]
        U, _, Vt = np.linalg.svd(R)
        R = U @ Vt
        contact = np.array([p[0], p[1], 0.0])
        g = np.eye(4)
        g[:3, :3], g[:3, 3] = R, p
        worst["contact"] = max(worst["contact"], np.linalg.norm(obj.c(eta[:2]) - contact))
        worst["finger_point"] = max(worst["finger_point"],
                                    np.linalg.norm(fin.c(eta[2:4]) - R.T @ (contact - p)))
        worst["height"] = max(worst["height"], abs(p[2] - rho))
        worst["residual"] = max(worst["residual"],
                                np.linalg.norm(_residual(obj, fin, eta, g)))
        # no slip / no twist from the integrated g by central differences in time
        yp, ym = sol.sol(t + h), sol.sol(t - h)
        Rd = (yp[:9] - ym[:9]).reshape(3, 3) / (2 * h)
        pd = (yp[9:12] - ym[9:12]) / (2 * h)
        q = R.T @ (contact - p)                        # material point of the finger in contact
        worst["slip"] = max(worst["slip"], np.linalg.norm(Rd @ q + pd))
        W = Rd @ R.T
        worst["spin"] = max(worst["spin"], abs(unskew(0.5 * (W - W.T))[2]))
    assert worst["contact"] < 1e-8, worst
    assert worst["finger_point"] < 1e-8, worst
    assert worst["height"] < 1e-9, worst
    assert worst["residual"] < 1e-8, worst
    assert worst["slip"] < 1e-6, worst
    assert worst["spin"] < 1e-6, worst
    # closed form for the path of the contact on the plane: ṗ_xy = ρ (w₁, w₂)
    yT = sol.sol(T)
    expected = eta0[:2] + rho * np.array([np.sin(T), 0.25 * (1 - np.cos(2 * T))])
    np.testing.assert_allclose(yT[12:14], expected, atol=1e-9)


# ---------------------------------------------------------------------------------------
# 5. bad input
def test_non_orthogonal_chart_rejected():
    S = ChartSurface(lambda a: np.array([a[0], a[0] + a[1], 0.0]), name="skewed")
    with pytest.raises(ValueError, match=r"chart not orthogonal at \(u, v\)"):
        S.metric((0.1, 0.2))
    with pytest.raises(ValueError, match="chart not orthogonal"):
        relative_curvature(S, Sphere(1.0), [0, 0, 0, 0, 0])


def test_irregular_chart_rejected():
    S = ChartSurface(lambda a: np.array([a[0], 0.0, 0.0]))
    with pytest.raises(ValueError, match="chart not regular"):
        S.curvature((0.0, 0.0))
    with pytest.raises(ValueError, match="outside the chart domain"):
        Sphere(1.0).c((np.pi / 2, 0.0))


def test_singular_relative_curvature():
    eta = [0.1, 0.2, 0.3, 0.4, 0.5]
    with pytest.raises(SingularityError, match="relative curvature"):
        relative_curvature(Plane(), Plane(), eta)
    # a sphere inside a hollow sphere of the same radius: K_o + K̃_f = −I/ρ + I/ρ = 0
    with pytest.raises(SingularityError, match="relative curvature"):
        rolling_rates(Sphere(0.5).swapped(), Sphere(0.5), eta, [1.0, 0, 0])
    assert issubclass(SingularityError, ValueError)


def test_wrong_shapes_and_values():
    obj, fin = Plane(), Sphere(0.3)
    eta = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    with pytest.raises(ValueError, match=r"rolling_rates: eta.*shape \(5,\)"):
        rolling_rates(obj, fin, eta[:4], [0, 0, 1])
    with pytest.raises(ValueError, match=r"rolling_rates: omega.*shape \(3,\)"):
        rolling_rates(obj, fin, eta, [0, 1])
    with pytest.raises(ValueError, match="NaN"):
        rolling_rates(obj, fin, eta, [0, np.nan, 1])
    with pytest.raises(ValueError, match="separates the surfaces"):
        rolling_rates(obj, fin, eta, [0, 0, 0], [0, 0, 1.0])
    with pytest.raises(ValueError, match="must be a Surface"):
        rolling_rates("plane", fin, eta, [0, 0, 1])
    with pytest.raises(ValueError, match="radius"):
        Sphere(-1.0)
    with pytest.raises(ValueError, match=r"alpha.*shape \(2,\)"):
        fin.curvature([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="w_t"):
        tangent_rates(obj, fin, eta, [1.0, 2.0, 3.0])
    g = contact_frame_pose(obj, fin, eta)
    g_off = g.copy()
    g_off[2, 3] += 0.01                                        # lifted off the plane
    with pytest.raises(ValueError, match="not a contact configuration"):
        contact_coordinates(obj, fin, g_off, eta)
    with pytest.raises(ValueError, match="SO\\(3\\)"):
        contact_residual(obj, fin, eta, np.diag([1.0, 1.0, -1.0, 1.0]))
