"""PoE kinematics and the grasp constraint (thesis §2.4, eqs. 2.17–2.19).

Oracles: modern_robotics (independent PoE implementation; twists ordered (ω, v) there),
closed-form planar 2-link kinematics, central finite differences of fk, and an analytic
inverse-kinematics grasp of a moving box (for eq. 2.19)."""
import modern_robotics as mr
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from grasp_control.errors import DimensionError
from grasp_control.mechanics.kinematics import (PoEChain, contact_jacobian,
                                                grasp_constraint_residual, hand_jacobian)
from grasp_control.mechanics.rigid import (homogeneous, prismatic_twist, revolute_twist,
                                           spatial_velocity, twist_exp)

SETTINGS = settings(max_examples=40, deadline=None)
# modern_robotics' MatrixExp6 treats |ωθ| < 1e-6 as zero (NearZero), an O(1e-6) error of the
# oracle; keep joint values either 0 or clear of that band.
ANGLE = st.floats(-4, 4).filter(lambda x: x == 0.0 or abs(x) > 1e-5)
Z = np.array([0.0, 0.0, 1.0])


def to_mr(twists):
    """(n, 6) (v, ω) rows → modern_robotics' 6×n (ω, v) columns."""
    return np.hstack([twists[:, 3:], twists[:, :3]]).T


def from_mr(J):
    return np.vstack([J[3:], J[:3]])


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def random_chain(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    twists = []
    for _ in range(n):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        if rng.random() < 0.7:
            twists.append(revolute_twist(d, rng.normal(size=3)))
        else:
            twists.append(prismatic_twist(d))
    g0 = homogeneous(random_rotation(rng), rng.normal(size=3))
    theta = rng.uniform(-np.pi, np.pi, size=n)
    return PoEChain(np.array(twists), g0), theta, rng


def planar_two_link(l1=0.7, l2=0.4, base=np.zeros(3)):
    base = np.asarray(base, float)
    tw = np.array([revolute_twist(Z, base), revolute_twist(Z, base + [l1, 0, 0])])
    return PoEChain(tw, homogeneous(np.eye(3), base + [l1 + l2, 0, 0]))


def scara(l1=0.4, l2=0.3, h=0.5):
    """RRPR SCARA: two vertical revolutes, a vertical prismatic, a vertical wrist revolute."""
    tw = np.array([revolute_twist(Z, [0, 0, 0]), revolute_twist(Z, [l1, 0, 0]),
                   prismatic_twist(Z), revolute_twist(Z, [l1 + l2, 0, 0])])
    return PoEChain(tw, homogeneous(np.eye(3), [l1 + l2, 0, h]))


def fd_twist(chain, theta, thetadot, h=1e-6, body=False):
    gp, gm = chain.fk(theta + h * thetadot), chain.fk(theta - h * thetadot)
    g = chain.fk(theta)
    gdot = (gp - gm) / (2 * h)
    if body:  # g⁻¹ġ = Ad_{g⁻¹} (ġ g⁻¹)
        from grasp_control.mechanics.rigid import adjoint, inverse
        return adjoint(inverse(g)) @ spatial_velocity(g, gdot)
    return spatial_velocity(g, gdot)


# ---------------------------------------------------------------- modern_robotics oracle
def check_against_mr(chain, theta):
    S = to_mr(chain.twists)
    M = np.array(chain.g0)
    np.testing.assert_allclose(chain.fk(theta), mr.FKinSpace(M, S, theta), atol=1e-12)
    np.testing.assert_allclose(chain.spatial_jacobian(theta), from_mr(mr.JacobianSpace(S, theta)),
                               atol=1e-12)
    Blist = mr.Adjoint(mr.TransInv(M)) @ S
    np.testing.assert_allclose(chain.fk(theta), mr.FKinBody(M, Blist, theta), atol=1e-12)
    np.testing.assert_allclose(chain.body_jacobian(theta), from_mr(mr.JacobianBody(Blist, theta)),
                               atol=1e-12)


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_random_chain_matches_modern_robotics(seed):
    chain, theta, _ = random_chain(seed)
    check_against_mr(chain, theta)


@SETTINGS
@given(st.lists(ANGLE, min_size=2, max_size=2))
def test_planar_two_link_matches_mr_and_closed_form(theta):
    theta = np.array(theta)
    l1, l2 = 0.7, 0.4
    chain = planar_two_link(l1, l2)
    check_against_mr(chain, theta)
    t1, t12 = theta[0], theta[0] + theta[1]
    p = chain.fk(theta)[:3, 3]
    np.testing.assert_allclose(p, [l1 * np.cos(t1) + l2 * np.cos(t12),
                                   l1 * np.sin(t1) + l2 * np.sin(t12), 0.0], atol=1e-12)
    # closed-form Jacobian of the tip point (world-aligned)
    Jp = chain.jacobian_at_point(theta, p)
    Jcf = np.array([[-l1 * np.sin(t1) - l2 * np.sin(t12), -l2 * np.sin(t12)],
                    [l1 * np.cos(t1) + l2 * np.cos(t12), l2 * np.cos(t12)]])
    np.testing.assert_allclose(Jp[:2], Jcf, atol=1e-12)
    np.testing.assert_allclose(Jp[2:5], 0.0, atol=1e-12)
    np.testing.assert_allclose(Jp[5], [1.0, 1.0], atol=1e-12)


@SETTINGS
@given(st.lists(ANGLE, min_size=4, max_size=4))
def test_scara_matches_modern_robotics(theta):
    check_against_mr(scara(), np.array(theta))


# ---------------------------------------------------------------- finite differences
@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_jacobians_match_finite_differences(seed):
    chain, theta, rng = random_chain(seed)
    thetadot = rng.normal(size=chain.n)
    np.testing.assert_allclose(chain.spatial_jacobian(theta) @ thetadot,
                               fd_twist(chain, theta, thetadot), atol=1e-7)
    np.testing.assert_allclose(chain.body_jacobian(theta) @ thetadot,
                               fd_twist(chain, theta, thetadot, body=True), atol=1e-7)
    # a point fixed on the last link: p(θ) = K(θ) g0 p_local
    p_local = np.append(rng.normal(size=3), 1.0)
    p = (chain.fk(theta) @ p_local)[:3]
    h = 1e-6
    pdot = ((chain.fk(theta + h * thetadot) @ p_local)[:3]
            - (chain.fk(theta - h * thetadot) @ p_local)[:3]) / (2 * h)
    Jp = chain.jacobian_at_point(theta, p)
    np.testing.assert_allclose(Jp[:3] @ thetadot, pdot, atol=1e-7)
    np.testing.assert_allclose(Jp[3:], chain.spatial_jacobian(theta)[3:], atol=1e-14)


# ---------------------------------------------------------------- grasp constraint (2.19)
def planar_ik(base, target, l1, l2, elbow):
    d = np.asarray(target)[:2] - np.asarray(base)[:2]
    c2 = (d @ d - l1**2 - l2**2) / (2 * l1 * l2)
    assert abs(c2) < 1, "target out of reach"
    t2 = elbow * np.arccos(c2)
    t1 = np.arctan2(d[1], d[0]) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    return np.array([t1, t2])


def S(r):
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


@SETTINGS
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.floats(-0.5, 0.5))
def test_hand_jacobian_satisfies_grasp_constraint(twist, phi0):
    """Two planar 2-link fingers hold a box at fixed contacts (fingertips); the box moves
    along a random planar twist. Joint rates come from analytic IK + finite differences,
    independent of J. Then Gᵀ ẋ_o = J θ̇ (eq. 2.19)."""
    l1 = l2 = 0.1
    w = 0.03                                     # half-width of the box
    bases = [np.array([-0.08, 0.0, 0.0]), np.array([0.08, 0.0, 0.0])]
    elbows = [-1.0, 1.0]
    locals_ = [np.array([-w, 0.0, 0.0, 1.0]), np.array([w, 0.0, 0.0, 1.0])]
    fingers = [planar_two_link(l1, l2, b) for b in bases]
    c, s = np.cos(phi0), np.sin(phi0)
    g_o0 = homogeneous(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]), [0.0, 0.12, 0.0])
    xi = 0.2 * np.array([twist[0], twist[1], 0.0, 0.0, 0.0, 2 * twist[2]])  # spatial twist

    def joints(t):
        g = twist_exp(xi, t) @ g_o0
        return [planar_ik(b, g @ pl, l1, l2, e) for b, pl, e in zip(bases, locals_, elbows)]

    h = 1e-6
    thetas = joints(0.0)
    thetadot = np.concatenate([(a - b) / (2 * h) for a, b in zip(joints(h), joints(-h))])
    p_o = g_o0[:3, 3]
    xdot = np.concatenate([xi[:3] + np.cross(xi[3:], p_o), xi[3:]])   # (v_o, ω_o)

    B = np.vstack([np.eye(3), np.zeros((3, 3))])  # point contact with friction (2.3)
    Gs, pairs = [], []
    for f, th, pl in zip(fingers, thetas, locals_):
        c_i = (g_o0 @ pl)[:3]
        np.testing.assert_allclose(f.fk(th)[:3, 3], c_i, atol=1e-12)   # IK sanity
        Gi = np.block([[np.eye(3), np.zeros((3, 3))], [S(c_i - p_o), np.eye(3)]]) @ B
        Gs.append(Gi)
        pairs.append((B, contact_jacobian(f.spatial_jacobian(th), c_i)))
    G = np.hstack(Gs)
    J = hand_jacobian(pairs)
    assert J.shape == (6, 4)
    res = grasp_constraint_residual(G, J, xdot, thetadot)
    np.testing.assert_allclose(res, 0.0, atol=1e-8)
    # the check has teeth: a wrong object velocity violates it whenever the box moves
    if np.linalg.norm(xi) > 1e-3:
        assert np.linalg.norm(grasp_constraint_residual(G, J, -xdot, thetadot)) > 1e-4


def test_contact_jacobian_sign():
    """ω = e_z, reference point at the origin, contact at e_x: v_c = ω × r = e_y."""
    J_f = np.zeros((6, 1))
    J_f[5, 0] = 1.0
    Jc = contact_jacobian(J_f, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(Jc[:, 0], [0, 1, 0, 0, 0, 1])


def test_hand_jacobian_block_structure():
    B1 = np.vstack([np.eye(3), np.zeros((3, 3))])
    B2 = np.zeros((6, 1))
    B2[2] = 1.0
    J1, J2 = np.arange(12.0).reshape(6, 2), np.arange(18.0).reshape(6, 3)
    J = hand_jacobian([(B1, J1), (B2, J2)])
    assert J.shape == (4, 5)
    np.testing.assert_array_equal(J[:3, :2], J1[:3])
    np.testing.assert_array_equal(J[3:, 2:], J2[2:3])
    np.testing.assert_array_equal(J[:3, 2:], 0.0)
    np.testing.assert_array_equal(J[3:, :2], 0.0)


# ---------------------------------------------------------------- bad input
def test_bad_input_raises_value_error():
    chain = planar_two_link()
    with pytest.raises(ValueError, match="PoEChain.fk: theta"):
        chain.fk([0.0])
    with pytest.raises(ValueError, match="NaN"):
        chain.spatial_jacobian([0.0, np.nan])
    with pytest.raises(ValueError, match="twists"):
        PoEChain(np.zeros((2, 5)), np.eye(4))
    with pytest.raises(ValueError, match="g0"):
        PoEChain(np.zeros((1, 6)), 2 * np.eye(4))
    with pytest.raises(ValueError, match="p_world"):
        chain.jacobian_at_point([0, 0], [1, 2])
    with pytest.raises(ValueError, match="J_f"):
        contact_jacobian(np.zeros((5, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="B_0"):
        hand_jacobian([(np.zeros((5, 3)), np.zeros((6, 2)))])
    with pytest.raises(ValueError, match="at least one"):
        hand_jacobian([])
    with pytest.raises(DimensionError, match="grasp_constraint_residual"):
        grasp_constraint_residual(np.zeros((6, 3)), np.zeros((4, 2)), np.zeros(6), np.zeros(2))
    with pytest.raises(ValueError, match="thetadot"):
        grasp_constraint_residual(np.zeros((6, 3)), np.zeros((3, 2)), np.zeros(6), np.zeros(3))
