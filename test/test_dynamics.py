"""OpenChain (thesis §3.2, eqs. 3.1–3.3; Theorem 3.1).

Oracles: MuJoCo (mj_fullM, qfrc_bias, qfrc_damper, site/body poses, mj_jac*) on the test MJCF;
the textbook closed form of a point-mass planar 2-link arm; central finite differences (Ṁ, J,
J̇); pin.rnea; and the PoE chain of kinematics.py built from MuJoCo's joint axes/anchors."""
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings, strategies as st

from grasp_control.mechanics.dynamics import OpenChain
from grasp_control.mechanics.kinematics import PoEChain
from grasp_control.mechanics.rigid import prismatic_twist, revolute_twist, spatial_velocity

XML = Path(__file__).parent / "data" / "two_link_finger.xml"
CHAINS = {"finger": ("f_link1", "f_tip_site"), "scara": ("s_link1", "s_tool"),
          "box": ("box", "box_center")}
SETTINGS = settings(max_examples=30, deadline=None)
SEEDS = st.integers(0, 2**32 - 1)
MJ = mujoco.MjModel.from_xml_path(str(XML))
CH = {k: OpenChain.from_mjcf(XML, *v) for k, v in CHAINS.items()}


def state(chain, seed):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-1.5, 1.5, chain.nq), rng.normal(size=chain.nv),
            rng.normal(size=chain.nv), rng)


def mj_state(seed):
    rng = np.random.default_rng(seed)
    d = mujoco.MjData(MJ)
    d.qpos[:] = rng.uniform(-1.5, 1.5, MJ.nq)
    d.qvel[:] = rng.normal(size=MJ.nv)
    mujoco.mj_forward(MJ, d)
    return d


# ------------------------------------------------------------------ MuJoCo as the oracle
@pytest.mark.parametrize("name", list(CHAINS))
@SETTINGS
@given(seed=SEEDS)
def test_matches_mujoco_dynamics(name, seed):
    ch, d = CH[name], mj_state(seed)
    qa, da = ch.mj_qpos_adr, ch.mj_dof_adr
    q, v = d.qpos[qa], d.qvel[da]
    Mfull = np.zeros((MJ.nv, MJ.nv))
    mujoco.mj_fullM(MJ, d, Mfull)
    M = ch.M(q)
    np.testing.assert_allclose(M, Mfull[np.ix_(da, da)], rtol=1e-10, atol=1e-12)
    others = np.setdiff1d(np.arange(MJ.nv), da)
    np.testing.assert_array_equal(Mfull[np.ix_(da, others)], 0.0)   # chains are independent
    np.testing.assert_allclose(ch.C(q, v) @ v + ch.N(q), d.qfrc_bias[da], rtol=1e-10, atol=1e-12)
    # viscous damping in N (MuJoCo: qfrc_damper = −damping · qvel)
    np.testing.assert_allclose(ch.N(q, v) - ch.N(q), -d.qfrc_damper[da], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("name", list(CHAINS))
@SETTINGS
@given(seed=SEEDS)
def test_matches_mujoco_kinematics(name, seed):
    ch, d = CH[name], mj_state(seed)
    q, da = d.qpos[ch.mj_qpos_adr], ch.mj_dof_adr
    jacp, jacr = np.zeros((3, MJ.nv)), np.zeros((3, MJ.nv))
    for fname in ch.frame_names[1:]:
        sid = mujoco.mj_name2id(MJ, mujoco.mjtObj.mjOBJ_SITE, fname)
        g = ch.fk(q, fname)
        if sid >= 0:
            p, R = d.site_xpos[sid], d.site_xmat[sid].reshape(3, 3)
            mujoco.mj_jacSite(MJ, d, jacp, jacr, sid)
        else:
            bid = mujoco.mj_name2id(MJ, mujoco.mjtObj.mjOBJ_BODY, fname)
            p, R = d.xpos[bid], d.xmat[bid].reshape(3, 3)
            mujoco.mj_jacBody(MJ, d, jacp, jacr, bid)
        np.testing.assert_allclose(g[:3, 3], p, atol=1e-12)
        np.testing.assert_allclose(g[:3, :3], R, atol=1e-12)
        J = ch.jacobian(q, fname)
        np.testing.assert_allclose(J, np.vstack([jacp, jacr])[:, da], atol=1e-12)
    # a world point rigidly attached to the tip frame
    rng = np.random.default_rng(seed)
    p = ch.fk(q)[:3, 3] + 0.1 * rng.normal(size=3)
    bid = MJ.site_bodyid[mujoco.mj_name2id(MJ, mujoco.mjtObj.mjOBJ_SITE, CHAINS[name][1])]
    mujoco.mj_jac(MJ, d, jacp, jacr, p, bid)
    np.testing.assert_allclose(ch.jacobian(q, point=p), np.vstack([jacp, jacr])[:, da],
                               atol=1e-12)


def test_point_mass_two_link_closed_form():
    """Model built in code: point masses m1, m2 at the link ends, gravity −y. Textbook closed
    form (relative angles): M11 = m1 l1² + m2(l1² + l2² + 2 l1 l2 c2), M12 = m2(l2² + l1 l2 c2),
    M22 = m2 l2²; N = g [(m1+m2) l1 c1 + m2 l2 c12, m2 l2 c12]."""
    l1, l2, m1, m2, g = 0.7, 0.5, 1.3, 0.8, 9.81
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, -g, 0.0]), np.zeros(3))
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    model.appendBodyToJoint(j1, pin.Inertia(m1, np.array([l1, 0, 0]), np.zeros((3, 3))),
                            pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([l1, 0, 0])), "j2")
    model.appendBodyToJoint(j2, pin.Inertia(m2, np.array([l2, 0, 0]), np.zeros((3, 3))),
                            pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", j2, pin.SE3(np.eye(3), np.array([l2, 0, 0])),
                             pin.FrameType.OP_FRAME))
    ch = OpenChain(model)
    assert ch.tip_frame == "tip" and ch.joint_names == ["j1", "j2"]
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, v = rng.uniform(-3, 3, 2), rng.normal(size=2)
        c1, c2, c12 = np.cos(q[0]), np.cos(q[1]), np.cos(q[0] + q[1])
        s2 = np.sin(q[1])
        M = np.array([[m1 * l1**2 + m2 * (l1**2 + l2**2 + 2 * l1 * l2 * c2),
                       m2 * (l2**2 + l1 * l2 * c2)],
                      [m2 * (l2**2 + l1 * l2 * c2), m2 * l2**2]])
        np.testing.assert_allclose(ch.M(q), M, atol=1e-12)
        np.testing.assert_allclose(ch.N(q), g * np.array([(m1 + m2) * l1 * c1 + m2 * l2 * c12,
                                                          m2 * l2 * c12]), atol=1e-12)
        h = m2 * l1 * l2 * s2       # Coriolis/centrifugal vector of the closed form
        np.testing.assert_allclose(ch.C(q, v) @ v, [-h * (2 * v[0] * v[1] + v[1]**2),
                                                    h * v[0]**2], atol=1e-12)
        np.testing.assert_allclose(ch.fk(q)[:2, 3], [l1 * c1 + l2 * c12,
                                                     l1 * np.sin(q[0]) + l2 * np.sin(q[0] + q[1])],
                                   atol=1e-12)


# ------------------------------------------------------------------ structural properties
@pytest.mark.parametrize("name", list(CHAINS))
@SETTINGS
@given(seed=SEEDS)
def test_theorem_3_1_and_rnea(name, seed):
    ch = CH[name]
    q, v, _, _ = state(ch, seed)
    M = ch.M(q)
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0.0
    h = 1e-6
    Mdot = (ch.M(q + h * v) - ch.M(q - h * v)) / (2 * h)
    A = Mdot - 2 * ch.C(q, v)
    scale = np.abs(Mdot).max() + np.abs(ch.C(q, v)).max() + 1e-12
    # FD truncation O(h²) relative to the terms, plus round-off ~ eps·|M|/h
    assert np.abs(A + A.T).max() <= 1e-7 * scale + 1e-9 * np.abs(M).max()
    np.testing.assert_allclose(ch.C(q, v) @ v + ch.N(q), ch.rnea(q, v, np.zeros(ch.nv)),
                               rtol=1e-10, atol=1e-12)
    a = np.random.default_rng(seed).normal(size=ch.nv)
    np.testing.assert_allclose(M @ a + ch.C(q, v) @ v + ch.N(q), ch.rnea(q, v, a),
                               rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("name", list(CHAINS))
@SETTINGS
@given(seed=SEEDS)
def test_jacobian_and_jacobian_dot_match_finite_differences(name, seed):
    ch = CH[name]
    q, v, _, rng = state(ch, seed)
    h = 1e-6
    g = ch.fk(q)
    gdot = (ch.fk(q + h * v) - ch.fk(q - h * v)) / (2 * h)
    xi = spatial_velocity(g, gdot)                         # (v_s, ω) of the tip frame
    vel = np.concatenate([gdot[:3, 3], xi[3:]])            # world-aligned (ṗ, ω)
    J = ch.jacobian(q)
    np.testing.assert_allclose(J @ v, vel, atol=1e-7)

    p_local = np.append(0.1 * rng.normal(size=3), 1.0)     # a point fixed in the tip frame

    def point(qq):
        return (ch.fk(qq) @ p_local)[:3]

    pdot = (point(q + h * v) - point(q - h * v)) / (2 * h)
    Jp = ch.jacobian(q, point=point(q))
    np.testing.assert_allclose(Jp[:3] @ v, pdot, atol=1e-7)
    np.testing.assert_allclose(Jp[3:], J[3:], atol=1e-15)

    h = 1e-5
    dJ = (ch.jacobian(q + h * v) - ch.jacobian(q - h * v)) / (2 * h)
    np.testing.assert_allclose(ch.jacobian_dot(q, v), dJ, atol=1e-7)
    dJp = (ch.jacobian(q + h * v, point=point(q + h * v))
           - ch.jacobian(q - h * v, point=point(q - h * v))) / (2 * h)
    np.testing.assert_allclose(ch.jacobian_dot(q, v, point=point(q)), dJp, atol=1e-7)


def poe_from_mujoco(name):
    """PoE chain built from MuJoCo's world joint axes/anchors at qpos0 (θ = q − qpos0)."""
    ch = CH[name]
    d = mujoco.MjData(MJ)
    mujoco.mj_forward(MJ, d)
    twists = []
    for qa in ch.mj_qpos_adr:
        j = int(np.flatnonzero(MJ.jnt_qposadr == qa)[0])
        if MJ.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            twists.append(revolute_twist(d.xaxis[j], d.xanchor[j]))
        else:
            twists.append(prismatic_twist(d.xaxis[j]))
    sid = mujoco.mj_name2id(MJ, mujoco.mjtObj.mjOBJ_SITE, CHAINS[name][1])
    g0 = np.eye(4)
    g0[:3, :3], g0[:3, 3] = d.site_xmat[sid].reshape(3, 3), d.site_xpos[sid]
    return PoEChain(np.array(twists), g0), MJ.qpos0[ch.mj_qpos_adr]


@pytest.mark.parametrize("name", list(CHAINS))
@SETTINGS
@given(seed=SEEDS)
def test_agrees_with_poe_chain(name, seed):
    """OpenChain's world-aligned point Jacobian = spatial Jacobian shifted: v_p = v_s + ω × p."""
    ch = CH[name]
    poe, qpos0 = poe_from_mujoco(name)
    q, _, _, rng = state(ch, seed)
    theta = q - qpos0
    np.testing.assert_allclose(ch.fk(q), poe.fk(theta), atol=1e-12)
    Js = poe.spatial_jacobian(theta)
    for p in (ch.fk(q)[:3, 3], ch.fk(q)[:3, 3] + 0.1 * rng.normal(size=3)):
        Jp = ch.jacobian(q, point=p)
        np.testing.assert_allclose(Jp[:3], Js[:3] + np.cross(Js[3:], p, axis=0), atol=1e-12)
        np.testing.assert_allclose(Jp[3:], Js[3:], atol=1e-12)


# ------------------------------------------------------------------ errors
def test_bad_input_raises_value_error():
    ch = CH["finger"]
    with pytest.raises(ValueError, match=r"OpenChain.M: q must have shape \(2,\)"):
        ch.M(np.zeros(3))
    with pytest.raises(ValueError, match="OpenChain.C: v contains NaN"):
        ch.C(np.zeros(2), [0.0, np.nan])
    with pytest.raises(ValueError, match="OpenChain.N: q contains NaN"):
        ch.N([np.nan, 0.0])
    with pytest.raises(ValueError, match="OpenChain.rnea: a must have shape"):
        ch.rnea(np.zeros(2), np.zeros(2), np.zeros(1))
    with pytest.raises(ValueError, match="OpenChain.jacobian: unknown frame 'nope'"):
        ch.jacobian(np.zeros(2), "nope")
    with pytest.raises(ValueError, match="OpenChain.fk: unknown frame"):
        ch.fk(np.zeros(2), "s_tool")                        # a frame of another chain
    with pytest.raises(ValueError, match="OpenChain.jacobian_dot: point must have shape"):
        ch.jacobian_dot(np.zeros(2), np.zeros(2), point=np.zeros(2))
    with pytest.raises(ValueError, match="OpenChain: unknown frame"):
        OpenChain(ch.model, tip_frame="nope")


@pytest.mark.parametrize("root, tip, match", [
    ("nope", "f_tip_site", "unknown root_body"),
    ("f_link1", "nope", "unknown tip"),
    ("f_link1", "s_tool", "not in the subtree"),
    ("f_link2", "f_tip_site", "ancestor body 'f_link1'"),
    ("f_link1", "f_link1", "hangs off"),
])
def test_from_mjcf_errors(root, tip, match):
    with pytest.raises(ValueError, match=match):
        OpenChain.from_mjcf(XML, root, tip)


def test_welded_base_as_root_gives_the_same_chain():
    a, b = CH["finger"], OpenChain.from_mjcf(XML, "finger_base", "f_tip_site")
    q = np.array([0.3, -0.7])
    assert b.joint_names == a.joint_names and "finger_base" in b.frame_names
    np.testing.assert_array_equal(b.M(q), a.M(q))
    np.testing.assert_array_equal(b.fk(q), a.fk(q))


@pytest.mark.parametrize("joint, match", [
    ('<joint name="j" type="ball"/>', "not a hinge or slide"),
    ('<joint name="j" type="hinge" axis="0 0 1" stiffness="3"/>', "spring"),
    ('', "no joints"),
])
def test_from_mjmodel_rejects_unsupported_joints(joint, match):
    xml = f"""<mujoco><worldbody><body name="b">{joint}
              <geom type="sphere" size="0.1"/></body></worldbody></mujoco>"""
    with pytest.raises(ValueError, match=match):
        OpenChain.from_mjmodel(mujoco.MjModel.from_xml_string(xml), "b", "b")
    with pytest.raises(ValueError, match="no such file"):
        OpenChain.from_mjcf("/nonexistent.xml", "b", "b")
