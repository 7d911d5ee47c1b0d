"""Tests of grasp_control.mechanics.contact (Murray 1990, §2.2, §2.5).

Oracles: the thesis' closed form eq. 2.6 and its null vector; Pinocchio's SE3 action on
Force / Motion and modern_robotics' Adjoint for the 3-D contact maps; hand-computed friction
margins; an independent H-representation LP (positive spanning of ±e_j) for force closure;
the thesis' theorem "no frictionless contacts and G full rank ⇒ stable ⇔ prehensile" (§2.5);
a hand-built tetrahedron for the force-closure radius; closed-form 2-link Jacobians for
manipulability.
"""
import numpy as np
import pinocchio as pin
import modern_robotics as mr
import pytest
from hypothesis import assume, given, settings, strategies as st
from scipy.linalg import block_diag, null_space
from scipy.optimize import linprog

from grasp_control.errors import DimensionError
from grasp_control.mechanics.contact import (
    Contact, contact_map, force_closure, force_closure_radius, friction_cone_constraints,
    friction_cone_generators, friction_cone_margin, grasp_map, in_friction_cone, manipulable,
    prehensile, selection_matrix)

SET = settings(max_examples=40, deadline=None)
angle = st.floats(-np.pi, np.pi, allow_nan=False)


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def disc_contact(theta, R=0.05, kind="point_friction", mu=0.5):
    u = np.array([np.cos(theta), np.sin(theta), 0.0])
    return Contact(kind, R * u, u, mu=None if kind == "frictionless" else mu)


# --------------------------------------------------------------------------------- eq. 2.6

@SET
@given(phi=angle, r=st.floats(1e-3, 2.0))
def test_eq_2_6_planar_two_finger_grasp_map(phi, r):
    u = np.array([np.cos(phi), np.sin(phi), 0.0])
    cs = [Contact("point_friction", -r * u, -u, mu=0.4),
          Contact("point_friction", r * u, u, mu=0.4)]
    G = grasp_map(cs, planar=True, frame="object")
    s, c = np.sin(phi), np.cos(phi)
    G_thesis = np.array([[1, 0, 1, 0],
                         [0, 1, 0, 1],
                         [r * s, -r * c, -r * s, r * c]])
    np.testing.assert_allclose(G, G_thesis, atol=1e-14 * max(1, r))
    # the null vector after eq. 2.6 spans N(G)
    v = np.array([c, s, -c, -s])
    N = null_space(G)
    assert N.shape == (4, 1)
    assert abs(abs(N[:, 0] @ v) / np.linalg.norm(v) - 1.0) < 1e-12
    np.testing.assert_allclose(G @ v, 0, atol=1e-14 * max(1, r))
    # the squeeze pushes into the object: in contact coordinates it is pure normal force
    Gc = grasp_map(cs, planar=True)
    Nc = null_space(Gc)[:, 0]
    Nc = Nc * np.sign(Nc[0])
    np.testing.assert_allclose(Nc, [1 / np.sqrt(2), 0, 1 / np.sqrt(2), 0], atol=1e-12)


@SET
@given(theta=angle, r=st.floats(0.01, 1.0), fn=st.floats(-3, 3), ft=st.floats(-3, 3))
def test_planar_contact_frame_by_hand(theta, r, fn, ft):
    """Planar contact-frame columns: force fn·(−n) + ft·(z × (−n)), τ_z = r_x f_y − r_y f_x."""
    n = np.array([np.cos(theta), np.sin(theta)])
    p = np.array([0.3 * r, -0.7 * r])
    c = Contact("point_friction", [*p, 0], [*n, 0], mu=1.0)
    e_n = -n
    t = np.array([-e_n[1], e_n[0]])
    f = fn * e_n + ft * t
    expected = [f[0], f[1], p[0] * f[1] - p[1] * f[0]]
    np.testing.assert_allclose(contact_map(c, planar=True) @ [fn, ft], expected, atol=1e-12)
    # soft finger in the plane is a point with friction
    s = Contact("soft_finger", [*p, 0], [*n, 0], mu=1.0, mu_torsion=0.01)
    assert s.m == 4 and s.m_planar == 2
    np.testing.assert_allclose(contact_map(s, planar=True), contact_map(c, planar=True))


# --------------------------------------------------------------------------------- 3-D maps

vec3 = st.lists(st.floats(-1, 1), min_size=3, max_size=3)


@SET
@given(p=vec3, nv=vec3, kind=st.sampled_from(["frictionless", "point_friction",
                                               "soft_finger"]),
       twist=st.lists(st.floats(-2, 2), min_size=6, max_size=6))
def test_contact_map_against_pinocchio(p, nv, kind, twist):
    assume(np.linalg.norm(nv) > 0.1)
    n = unit(nv)
    c = Contact(kind, p, n, mu=None if kind == "frictionless" else 0.7,
                mu_torsion=0.02 if kind == "soft_finger" else None)
    C = c.frame
    # the contact frame: rotation, first axis the inward normal
    np.testing.assert_allclose(C.T @ C, np.eye(3), atol=1e-14)
    assert np.linalg.det(C) > 0.999
    np.testing.assert_allclose(C[:, 0], -n, atol=1e-15)
    X = pin.SE3(C, np.asarray(p))
    # local wrench basis: force along local x, y, z; torsion about local x (= e_n)
    local = [pin.Force(e, np.zeros(3)) for e in np.eye(3)]
    local = local[:c.m] if kind != "soft_finger" else local + [pin.Force(np.zeros(3),
                                                                         np.eye(3)[0])]
    expect = np.column_stack([X.act(F).vector for F in local])
    np.testing.assert_allclose(contact_map(c), expect, atol=1e-13)
    # object-axis force coordinates (eq. 2.3 as written): force columns are [I; S(r)]
    Xo = pin.SE3(np.eye(3), np.asarray(p))
    Go = contact_map(c, frame="object")
    if kind != "frictionless":
        expect_o = np.column_stack([Xo.act(pin.Force(e, np.zeros(3))).vector
                                    for e in np.eye(3)])
        np.testing.assert_allclose(Go[:, :3], expect_o, atol=1e-13)
    # Gᵀ maps the object twist to the conjugate contact velocities (§2.2)
    M = X.actInv(pin.Motion(np.array(twist)))
    v_local = np.concatenate([M.linear, M.angular[:1]])
    np.testing.assert_allclose(contact_map(c).T @ twist, v_local[:c.m], atol=1e-12)
    # modern_robotics: F_o = Ad_{T_co}ᵀ F_c with wrenches ordered (m, f)
    T_oc = mr.RpToTrans(C, np.asarray(p))
    AdT = mr.Adjoint(mr.TransInv(T_oc)).T
    for j, F in enumerate(local):
        Fo = AdT @ np.concatenate([F.angular, F.linear])
        np.testing.assert_allclose(contact_map(c)[:, j], np.concatenate([Fo[3:], Fo[:3]]),
                                   atol=1e-12)


def test_selection_matrices_eqs_2_2_to_2_4():
    n = unit([0.2, -0.3, 0.9])
    fl = Contact("frictionless", [0, 0, 1], n)
    pf = Contact("point_friction", [0, 0, 1], n, mu=0.3)
    sf = Contact("soft_finger", [0, 0, 1], n, mu=0.3, mu_torsion=0.01)
    assert (fl.m, pf.m, sf.m) == (1, 3, 4)
    assert (fl.m_planar, pf.m_planar, sf.m_planar) == (1, 2, 2)
    np.testing.assert_allclose(selection_matrix(fl), np.r_[-n, 0, 0, 0][:, None])
    np.testing.assert_allclose(selection_matrix(pf, frame="object"),
                               np.vstack([np.eye(3), np.zeros((3, 3))]))
    Bs = selection_matrix(sf, frame="object")
    np.testing.assert_allclose(Bs[:, 3], np.r_[0, 0, 0, -n])
    np.testing.assert_allclose(Bs[:, :3], np.vstack([np.eye(3), np.zeros((3, 3))]))


def test_grasp_map_stacks_and_planar_rows():
    cs = [disc_contact(t, kind=k) for t, k in [(0.1, "point_friction"), (2.0, "frictionless"),
                                             (-2.2, "point_friction")]]
    G3 = grasp_map(cs)
    assert G3.shape == (6, 7)
    np.testing.assert_allclose(G3[:, 3:4], contact_map(cs[1]))
    G2 = grasp_map(cs, planar=True)
    assert G2.shape == (3, 5)
    # planar map = rows (f_x, f_y, τ_z) of the in-plane columns of the spatial map
    cols = [0, 1, 3, 4, 5]
    np.testing.assert_allclose(G2, G3[np.ix_([0, 1, 5], cols)], atol=1e-15)


# ------------------------------------------------------------------------ friction cones

def test_friction_margin_hand_numbers():
    up = [0, 0, 1]                      # outward normal +z: pushing force is along −z
    pf = Contact("point_friction", [0, 0, 0], up, mu=0.5)
    sf = Contact("soft_finger", [0, 0, 0], up, mu=0.5, mu_torsion=0.02)
    fl = Contact("frictionless", [0, 0, 0], up)
    np.testing.assert_allclose(friction_cone_margin([pf], [2, 0.3, 0.4]), [0.5])
    np.testing.assert_allclose(friction_cone_margin([pf], [2, 0.3, 0.4], normalized=True),
                               [0.25])
    np.testing.assert_allclose(friction_cone_margin([pf], [1, 0.6, 0.8]), [-0.5])
    np.testing.assert_allclose(friction_cone_margin([sf], [2, 0.3, 0.4, 0.03]), [0.01])
    np.testing.assert_allclose(friction_cone_margin([sf], [2, 0.3, 0.4, -0.03],
                                                    normalized=True), [0.005])
    np.testing.assert_allclose(friction_cone_margin([fl, fl], [3.0, -1.0]), [0.0, -1.0])
    nm = friction_cone_margin([fl, pf], [3.0, -1, 0, 0], normalized=True)
    assert nm[0] == 0.0 and nm[1] == -np.inf
    # object axes: force (0.3, 0.4, −2) pushes down into the top face ⇒ f_n = 2, ‖f_t‖ = 0.5
    np.testing.assert_allclose(friction_cone_margin([pf], [0.3, 0.4, -2], frame="object"),
                               [0.5])
    np.testing.assert_allclose(friction_cone_margin([pf], [0.3, 0.4, 2], frame="object"),
                               [-1.5])
    # planar, outward normal +x: f = (−2, 0.7) ⇒ f_n = 2, |f_t| = 0.7
    pp = Contact("point_friction", [0.1, 0, 0], [1, 0, 0], mu=0.5)
    np.testing.assert_allclose(friction_cone_margin([pp], [-2, 0.7], planar=True,
                                                    frame="object"), [0.3])
    # membership, boundary included
    assert in_friction_cone([pf], [1, 0.5, 0])
    assert not in_friction_cone([pf], [1, 0.5, 1e-6])
    assert not in_friction_cone([pf], [-1, 0, 0])
    assert in_friction_cone([pf, fl], [1, 0.3, 0, 2])
    assert not in_friction_cone([pf, fl], [1, 0.3, 0, -2])
    assert not in_friction_cone([sf], [1, 0, 0, 0.021])


@SET
@given(mu=st.floats(0.05, 2.0), n=st.integers(3, 16), rho=st.floats(0, 1.5),
       th=st.floats(0, 2 * np.pi), fn=st.floats(0.01, 10), tau=st.floats(-1.5, 1.5))
def test_linearised_cone_is_inner(mu, n, rho, th, fn, tau):
    c = Contact("soft_finger", [0.1, 0.2, 0.3], unit([1, 2, 2]), mu=mu, mu_torsion=0.05)
    A = friction_cone_constraints([c], n_facets=n)
    E = friction_cone_generators([c], n_facets=n)
    assert np.all(A @ E <= 1e-12)                                  # H-rep ⊇ V-rep
    np.testing.assert_allclose(friction_cone_margin([c], E[:, 0]), [0], atol=1e-12)
    f = np.array([fn, rho * mu * fn * np.cos(th), rho * mu * fn * np.sin(th),
                  tau * 0.05 * fn])
    inside_lin = np.all(A @ f <= 1e-12 * fn)
    if inside_lin:                                                  # inner approximation
        assert in_friction_cone([c], f, tol=1e-12 * fn)
    if rho <= np.cos(np.pi / n) * (1 - 1e-9) and abs(tau) <= 1:    # inscribed radius
        assert inside_lin
    # the midpoint of a facet on the true circle is outside the polygon
    ph = np.pi / n
    g = np.array([1, mu * np.cos(ph), mu * np.sin(ph), 0])
    assert in_friction_cone([c], g, tol=1e-12) and np.any(A @ g > 0)
    # object-frame rows describe the same cone
    Ao = friction_cone_constraints([c], n_facets=n, frame="object")
    fo = np.concatenate([c.frame @ f[:3], f[3:]])
    np.testing.assert_allclose(Ao @ fo, A @ f, atol=1e-12 * max(1, fn))


# -------------------------------------------------------------- force closure, prehensile

def box_frictionless(y1=-0.5, y2=0.5, x3=0.5, x4=-0.5, a=0.1, b=0.06):
    """Four frictionless contacts on the faces of a 2a×2b box (left, right, top, bottom)."""
    return [Contact("frictionless", [-a, y1 * b, 0], [-1, 0, 0]),
            Contact("frictionless", [a, y2 * b, 0], [1, 0, 0]),
            Contact("frictionless", [x3 * a, b, 0], [0, 1, 0]),
            Contact("frictionless", [x4 * a, -b, 0], [0, -1, 0])]


def test_fig_2_9_stable_but_not_prehensile_frictionless_box():
    cs = box_frictionless()
    assert force_closure(cs, planar=True)
    assert not prehensile(cs, planar=True)            # int FC = ∅ (§2.5)
    # both off-centre pushes on the same side: the four wrenches no longer positively span
    assert not force_closure(box_frictionless(y1=0.5, y2=0.5, x3=0.5, x4=-0.5), planar=True)
    assert not force_closure(box_frictionless(y1=-0.5, y2=0.5, x3=-0.5, x4=0.5), planar=True)
    # three frictionless contacts can never give planar force closure
    assert not force_closure(cs[:3], planar=True)
    # radius against the tetrahedron built by hand: distance from 0 to each face
    a, b = 0.1, 0.06
    L = max(np.hypot(a, 0.5 * b), np.hypot(0.5 * a, b))
    W = np.array([[1, 0, 0.5 * b / L], [-1, 0, 0.5 * b / L],
                  [0, -1, -0.5 * a / L], [0, 1, -0.5 * a / L]])   # (f_x, f_y, τ_z / L)
    dists = []
    for i in range(4):
        P = np.delete(W, i, axis=0)
        nrm = np.cross(P[1] - P[0], P[2] - P[0])
        nrm /= np.linalg.norm(nrm)
        if nrm @ (W[i] - P[0]) > 0:
            nrm = -nrm                                 # outward
        dists.append(-(nrm @ -P[0]))                   # signed distance of 0 inside
    assert min(dists) > 0
    assert force_closure_radius(cs, planar=True) == pytest.approx(min(dists), rel=1e-12)


def test_fig_2_9_antipodal_friction_grasp():
    cs = [disc_contact(0.0), disc_contact(np.pi)]
    assert force_closure(cs, planar=True) and prehensile(cs, planar=True)
    # in space, two point contacts cannot resist a moment about their connecting line
    assert not force_closure(cs)
    assert np.linalg.matrix_rank(grasp_map(cs)) == 5
    soft = [Contact("soft_finger", c.position, c.normal, mu=0.5, mu_torsion=0.01) for c in cs]
    assert force_closure(soft) and prehensile(soft)


@pytest.mark.parametrize("beta", [0.2, 0.4, 0.7])
def test_two_finger_friction_angle(beta):
    """Chord between contacts makes angle β with both normals: force closure ⇔ tan β < μ."""
    mu_need = np.tan(beta)
    for mu, expect in [(0.8 * mu_need, False), (1.25 * mu_need, True)]:
        cs = [disc_contact(0.0, mu=mu), disc_contact(np.pi - 2 * beta, mu=mu)]
        assert force_closure(cs, planar=True) is expect
        assert prehensile(cs, planar=True) is expect


def two_link_J(l1, l2, q1, q2):
    """Closed-form planar 2-link fingertip Jacobian (linear velocity rows)."""
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q1 + q2), np.cos(q1 + q2)
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def test_fig_2_9_manipulability_lost_at_finger_singularity():
    R, l1, l2 = 0.04, 0.08, 0.06
    cs = [disc_contact(np.pi, R), disc_contact(0.0, R)]
    G = grasp_map(cs, planar=True, frame="object")   # object aligned with the world
    J1 = two_link_J(l1, l2, 0.4, 1.1)
    # bent right finger vs outstretched right finger (θ2 = 0, pointing −x at the contact)
    bent = block_diag(J1, two_link_J(l1, l2, np.pi - 0.5, 1.0))
    straight = block_diag(J1, two_link_J(l1, l2, np.pi, 0.0))
    nearly = block_diag(J1, two_link_J(l1, l2, np.pi, 1e-3))
    assert manipulable(G, bent)
    assert not manipulable(G, straight)
    assert manipulable(G, nearly)                    # singular only exactly at θ2 = 0
    # the lost direction: the right contact moving along the outstretched finger
    assert np.linalg.norm(G @ [0, 0, 1, 0]) > 0.9
    # an extra prismatic joint along the outstretched finger restores the lost direction;
    # one across it (parallel to the remaining range) does not
    J3 = np.hstack([two_link_J(l1, l2, np.pi, 0.0), [[1.0], [0.0]]])
    assert manipulable(G, block_diag(J1, J3))
    J3_bad = np.hstack([two_link_J(l1, l2, np.pi, 0.0), [[0.0], [1.0]]])
    assert not manipulable(G, block_diag(J1, J3_bad))


# ---------------------------------------------------- independent checks on random grasps

def lp_feasible(G, A, w, extra=None):
    """∃ f: G f = w, A f ≤ 0 (and Σ f_n ≤ 1 if extra = normal-force row)."""
    m = G.shape[1]
    A_ub, b_ub = A, np.zeros(A.shape[0])
    if extra is not None:
        A_ub, b_ub = np.vstack([A, extra]), np.append(b_ub, 1.0)
    for method in ("highs", "highs-ipm"):
        res = linprog(np.zeros(m), A_ub=A_ub, b_ub=b_ub, A_eq=G, b_eq=w,
                      bounds=[(None, None)] * m, method=method)
        if res.status in (0, 2):
            break
    assert res.status in (0, 2), res.message
    return res.status == 0


def positively_spans(cs, planar):
    G = grasp_map(cs, planar)
    A = friction_cone_constraints(cs, planar)
    d = G.shape[0]
    return all(lp_feasible(G, A, s * e) for e in np.eye(d) for s in (1, -1))


def random_grasp(draw, planar):
    k = draw(st.integers(2, 4))
    cs = []
    for _ in range(k):
        if planar:
            th = draw(angle)
            kind = draw(st.sampled_from(["frictionless", "point_friction"]))
            cs.append(disc_contact(th, 0.05, kind, draw(st.floats(0.05, 1.5))))
        else:
            v = np.array(draw(vec3))
            assume(np.linalg.norm(v) > 0.2)
            n = unit(v)
            kind = draw(st.sampled_from(["point_friction", "soft_finger"]))
            cs.append(Contact(kind, 0.05 * n, n, mu=draw(st.floats(0.05, 1.5)),
                              mu_torsion=0.01 if kind == "soft_finger" else None))
    return cs


@st.composite
def grasps(draw):
    planar = draw(st.booleans())
    cs = random_grasp(draw, planar)
    # the oracle LP is ill-posed for (nearly) coincident contacts; those have their own test
    assume(all(np.linalg.norm(a.normal - b.normal) > 1e-3
               for i, a in enumerate(cs) for b in cs[i + 1:]))
    return cs, planar


@settings(max_examples=50, deadline=None)
@given(grasps())
def test_force_closure_matches_lp_positive_span_and_thesis_equivalence(g):
    cs, planar = g
    eps = force_closure_radius(cs, planar)
    # rank-deficient grasps give eps == 0 exactly (kept); skip only near-marginal ones
    assume(eps == 0.0 or abs(eps) > 1e-6)
    fc = force_closure(cs, planar)
    assert fc == positively_spans(cs, planar)
    G = grasp_map(cs, planar)
    if all(c.kind != "frictionless" for c in cs) and np.linalg.matrix_rank(G) == G.shape[0]:
        assert prehensile(cs, planar) == fc          # §2.5: stable ⇔ prehensile


def test_near_duplicate_contacts_do_not_break_the_lps():
    """Regression (found by hypothesis): two contacts 1e-10 apart made HiGHS fail."""
    cs = [Contact("point_friction", [0, 0, -0.05], [0, 0, -1.0], mu=1.0),
          Contact("point_friction", [0, 1e-10, -0.05], unit([0, 2e-9, -1.0]), mu=1.0),
          Contact("point_friction", [0.05, 1e-10, 0], unit([1, 2e-9, 0]), mu=0.5)]
    assert not force_closure(cs)          # all normal forces push along +z or −x
    assert not prehensile(cs)
    twin = [Contact("point_friction", 0.05 * unit(v), unit(v), mu=0.8)
            for v in ([1, 0, 0], [1, 1e-10, 0], [-1, 0, 0])]
    assert prehensile(twin, planar=True) and force_closure(twin, planar=True)


def test_random_wrenches_resisted_by_force_closure_grasp():
    """A force-closure grasp resists random wrenches; a non-closure grasp misses many."""
    rng = np.random.default_rng(7)
    cs = [Contact("point_friction", 0.05 * unit(v), unit(v), mu=0.6)
          for v in ([1, 0, 0.2], [-0.5, 0.87, -0.1], [-0.5, -0.87, 0.3], [0, 0.1, 1])]
    assert force_closure(cs)
    G, A = grasp_map(cs), friction_cone_constraints(cs)
    eps = force_closure_radius(cs)
    L = max(np.linalg.norm(c.position) for c in cs)
    nrow = np.zeros(G.shape[1])
    nrow[::3] = 1.0                                   # Σ f_n (contact coordinates)
    for _ in range(40):
        w = rng.normal(size=6) * [1, 1, 1, L, L, L]
        assert lp_feasible(G, A, w)
        # within the radius the wrench is resisted with total normal force ≤ 1
        ws = w / np.linalg.norm(w / [1, 1, 1, L, L, L]) * eps * (1 - 1e-7)
        assert lp_feasible(G, A, ws, extra=nrow)
    # beyond the radius, in the worst direction found by sampling, at least one fails
    assert any(not lp_feasible(G, A, 1.01 * eps * w / np.linalg.norm(w), extra=nrow)
               for w in rng.normal(size=(400, 6)) * [1, 1, 1, 1, 1, 1])
    # a grasp that is not force closure: its wrench cone lies in a half-space
    bad = [disc_contact(0.0, mu=0.2), disc_contact(np.pi - 0.8, mu=0.2)]
    assert not force_closure(bad, planar=True)
    Gb, Ab = grasp_map(bad, planar=True), friction_cone_constraints(bad, planar=True)
    fails = sum(not lp_feasible(Gb, Ab, w) for w in rng.normal(size=(50, 3)))
    assert fails >= 10


# --------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("kwargs, match", [
    (dict(kind="sticky", position=[0, 0, 0], normal=[0, 0, 1]), "unknown kind"),
    (dict(kind="frictionless", position=[0, 0, 0], normal=[0, 0, 1.1]), "unit vector"),
    (dict(kind="point_friction", position=[0, 0, 0], normal=[0, 0, 1]), "mu missing"),
    (dict(kind="point_friction", position=[0, 0, 0], normal=[0, 0, 1], mu=0.0), "> 0"),
    (dict(kind="point_friction", position=[0, 0, 0], normal=[0, 0, 1], mu=-1), "> 0"),
    (dict(kind="point_friction", position=[0, 0, 0], normal=[0, 0, 1], mu=np.nan), "NaN"),
    (dict(kind="soft_finger", position=[0, 0, 0], normal=[0, 0, 1], mu=1), "mu_torsion"),
    (dict(kind="soft_finger", position=[0, 0, 0], normal=[0, 0, 1], mu=1, mu_torsion=0),
     "mu_torsion"),
    (dict(kind="point_friction", position=[0, 0, 0], normal=[0, 0, 1], mu=1,
          mu_torsion=0.1), "only for 'soft_finger'"),
    (dict(kind="frictionless", position=[0, 0, 0], normal=[0, 0, 1], mu=0.3), "no mu"),
    (dict(kind="frictionless", position=[np.nan, 0, 0], normal=[0, 0, 1]), "NaN"),
    (dict(kind="frictionless", position=[0, 0], normal=[0, 0, 1]), "shape"),
])
def test_contact_validation(kwargs, match):
    with pytest.raises(ValueError, match=match) as exc:
        Contact(**kwargs)
    assert "Contact" in str(exc.value)


def test_function_input_errors():
    c3 = Contact("point_friction", [0, 0, 0.1], [0, 0, 1], mu=0.5)
    c2 = disc_contact(0.3)
    with pytest.raises(ValueError, match="grasp_map: planar=True needs contacts with position z"):
        grasp_map([c3], planar=True)
    with pytest.raises(ValueError, match="grasp_map: frame must be"):
        grasp_map([c2], frame="world")
    with pytest.raises(ValueError, match="grasp_map: at least one contact"):
        grasp_map([])
    with pytest.raises(ValueError, match="expected a Contact"):
        grasp_map([c2, "finger"])
    with pytest.raises(DimensionError, match=r"friction_cone_margin: f must have shape \(3,\)"):
        friction_cone_margin([c2], [1, 0])
    with pytest.raises(ValueError, match="friction_cone_margin: f contains NaN"):
        friction_cone_margin([c2], [1, np.nan, 0])
    with pytest.raises(ValueError, match="n_facets must be an integer >= 3"):
        friction_cone_constraints([c2], n_facets=2)
    with pytest.raises(DimensionError, match="manipulable: G is"):
        manipulable(np.ones((3, 4)), np.ones((3, 3)))
    with pytest.raises(ValueError, match="manipulable: G or J contains NaN"):
        manipulable(np.ones((3, 4)), np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="force_closure: tol must be finite"):
        force_closure([c2], planar=True, tol=-1)
    with pytest.raises(ValueError, match="force_closure_radius: length"):
        force_closure_radius([c2], planar=True, length=0)
