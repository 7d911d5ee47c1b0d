"""The hand control trees of §4.3 run in-process against MuJoCo (issue 4, "Verification").

Every claim is checked on MuJoCo's ground truth (box pose, contact forces, sliding velocities),
never on the controllers' own estimates. Runs are shared between assertions (module fixtures);
the whole file simulates ~13 s of sim time (≈ 1 min on the 2-core machine).

Bounds are the values measured on 2026-12 (listed next to each) with a margin of ~2×.
"""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import least_squares

from grasp_control.hand.runner import run_inprocess
from grasp_control.hand.tree import HandGains
from grasp_control.mechanics.dynamics import OpenChain
from grasp_control.mechanics.redundancy import null_space_rows
from grasp_control.primitives import ComputedTorque, attach, control, define
from grasp_control.primitives.state import Expected, State


# ----------------------------------------------------------------------------- shared runs
@pytest.fixture(scope="module")
def hold5():
    return run_inprocess("fig4.6", "hold", 5.0)


@pytest.fixture(scope="module")
def tracking():
    """Translate 2 cm up and rotate 10° in 1 s (from t = 0.5 s), then hold to t = 2 s."""
    return {h: run_inprocess(h, "lift_rotate", 2.0) for h in ("fig4.6", "ct_top", "pd_only")}


STEP = (0.0, 0.005, 0.05)          # initial error: 5 mm in y, 0.05 rad in θ (x: none)


@pytest.fixture(scope="module")
def steps():
    return {h: run_inprocess(h, "step", 0.6, traj_kwargs={"step": STEP}) for h in ("fig4.6", "ct_top")}


def _err(res):
    tr = res.trace
    return tr["t"], tr["desired_pose"] - tr["object_pose"]


# ----------------------------------------------------------------------------- holding
def test_fig46_holds_the_box_for_5s(hold5):
    m, tr = hold5.metrics, hold5.trace
    # measured: slip 0.075 mm per finger (MuJoCo's soft-contact creep), box 0.075 mm low
    assert m["slip_distance_m"]["left"] < 0.5e-3 and m["slip_distance_m"]["right"] < 0.5e-3
    assert m["position_error_max_m"] < 0.2e-3
    assert m["angle_error_max_rad"] < 1e-3
    assert m["contact_lost_steps"] == 0 and m["grasp_held"]
    assert len(tr["t"]) == 5000


# ----------------------------------------------------------------------------- tracking
# measured (2 s lift_rotate): fig4.6 0.044 mm / 1.43 mrad; ct_top 0.022 mm / 0.56 mrad;
# pd_only 2.49 mm / 0.118 rad (no box feedback, no inertial compensation; fixed-contact g⁻¹
# while the tips roll). Bounds ~2×.
TRACK_BOUNDS = {"fig4.6": (0.1e-3, 3e-3), "ct_top": (0.05e-3, 1.2e-3), "pd_only": (5e-3, 0.25)}


@pytest.mark.parametrize("h", ["fig4.6", "ct_top", "pd_only"])
def test_tracking_lift_and_rotate(tracking, h):
    res = tracking[h]
    m = res.metrics
    t, e = _err(res)
    epos = np.linalg.norm(e[:, :2], axis=1)
    print(f"\n{h}: position error max {epos.max() * 1e3:.4f} mm, angle error max "
          f"{np.abs(e[:, 2]).max() * 1e3:.3f} mrad, final {epos[-1] * 1e3:.4f} mm / "
          f"{abs(e[-1, 2]) * 1e3:.3f} mrad")
    pb, ab = TRACK_BOUNDS[h]
    assert epos.max() < pb
    assert np.abs(e[:, 2]).max() < ab
    # the box really moved (ground truth): 2 cm up, turned by ≈ 10°
    dp = res.trace["object_pose"][-1] - res.trace["object_pose"][0]
    assert abs(dp[1] - 0.02) < pb
    assert abs(dp[2] - math.radians(10.0)) < ab
    if h != "pd_only":
        assert m["grasp_held"] and m["contact_lost_steps"] == 0


def test_ct_top_rotation_fixed(tracking):
    """The centralized computed torque turns the box as commanded (it used to reach 0.065 of
    0.17 rad and then fail in finger_ik): the box angle is shared with the fingers level."""
    tr = tracking["ct_top"].trace
    assert abs(tr["object_pose"][-1, 2] - math.radians(10.0)) < 1e-3


# ----------------------------------------------------------------------------- convergence (eq. 3.15)
def _fit_omega(t, e):
    """ω of e(t) = e0 (1 + ωt) e^{−ωt} (critically damped ë + 2ωė + ω²e = 0, ė(0) = 0)."""
    e0 = e[0]
    r = least_squares(lambda w: e0 * (1.0 + w[0] * t) * np.exp(-w[0] * t) - e, x0=[5.0])
    return float(r.x[0])


@pytest.mark.parametrize("h", ["fig4.6", "ct_top"])
def test_computed_torque_converges_at_the_predicted_rate(steps, h):
    g = HandGains()
    Kp, Kv = np.asarray(g.ct_Kp), np.asarray(g.ct_Kv)
    omega = np.sqrt(Kp)
    np.testing.assert_allclose(Kv, 2 * omega)            # critically damped: the model below
    t, e = _err(steps[h])
    # measured ω (pred 20): ct_top 20.2 (y), 19.9 (θ); fig4.6 21.6, 22.8 (its 100 Hz top over
    # the PD/feedforward levels)
    for axis in (1, 2):
        assert abs(e[0, axis] - STEP[axis]) < 1e-6 * max(1.0, STEP[axis] * 1e3)
        w = _fit_omega(t, e[:, axis])
        print(f"\n{h} axis {axis}: fitted ω = {w:.2f} rad/s, predicted {omega[axis]:.2f}")
        assert abs(w - omega[axis]) < 0.2 * omega[axis]
    assert np.abs(e[:, 0]).max() < 0.1e-3                 # no error in x: none in x (decoupled)


# ----------------------------------------------------------------------------- friction
def test_contact_forces_stay_inside_the_cones(hold5, tracking, steps):
    # every recorded step: the runner reads the forces MuJoCo applied with that step's torques
    for res in [hold5, tracking["fig4.6"], tracking["ct_top"], *steps.values()]:
        mg = res.trace["contact_margin"]
        assert np.isfinite(mg).all()
        assert mg.min() > 0.0, (res.hierarchy, res.trajectory, mg.min())
        assert res.metrics["min_cone_margin_N"] == pytest.approx(mg.min())
    # measured min margin 0.357 N while holding (cone_margin 0.2 N in the internal-force choice)
    assert hold5.metrics["min_cone_margin_N"] > 0.2


def test_too_small_squeeze_lets_the_box_slip():
    """0.3 N < mg/(2μ) = 0.613 N per finger, passed down unchanged (no SqueezePolicy)."""
    g = HandGains(squeeze=0.3, adapt_squeeze=False)
    res = run_inprocess("fig4.6", "hold", 0.3, gains=g)
    tr = res.trace
    drop = tr["object_pose"][0, 1] - tr["object_pose"][:, 1].min()
    # measured: the tangential forces sit on the cone boundary, then contact is lost; the box
    # falls (0.3 m in 0.3 s)
    assert drop > 5e-3
    assert res.metrics["min_cone_margin_N"] == pytest.approx(0.0, abs=1e-6) or res.metrics["contact_lost_steps"] > 0
    assert not res.metrics["grasp_held"]
    # the same hold with the policy raising the squeeze to the cone boundary holds
    res2 = run_inprocess("fig4.6", "hold", 0.3, gains=HandGains(squeeze=0.3, cone_margin=0.2))
    assert res2.metrics["position_error_max_m"] < 0.1e-3 and res2.trace["contact_margin"].min() > 0.0


# ----------------------------------------------------------------------------- disturbance
def test_push_is_rejected():
    res = run_inprocess("fig4.6", "hold", 1.5, push=(0.3, 0.2, 0.5, 0.0))
    t, e = _err(res)
    epos = np.linalg.norm(e[:, :2], axis=1)
    during = (t > 0.3) & (t < 0.5)
    # measured: max 1.02 mm / 22.8 mrad during the push, 0.019 mm / 0.12 mrad at 1.5 s
    assert epos[during].max() > 0.2e-3                   # the push did move the box
    assert res.metrics["final_position_error_m"] < 0.1e-3
    assert res.metrics["final_angle_error_rad"] < 1e-3
    assert epos.max() < 3e-3
    assert res.metrics["grasp_held"] and res.trace["contact_margin"].min() > 0.0


# ----------------------------------------------------------------------------- internal motions (eqs. 4.15-4.22)
def _three_link():
    model = pin.Model()
    model.gravity.linear = np.array([0.0, -9.81, 0.0])
    L, m = [0.1, 0.08, 0.06], [0.08, 0.05, 0.03]
    parent, X = 0, pin.SE3.Identity()
    for i in range(3):
        jid = model.addJoint(parent, pin.JointModelRZ(), X, f"j{i + 1}")
        Izz = m[i] * L[i] ** 2 / 12
        I = pin.Inertia(m[i], np.array([L[i] / 2, 0.0, 0.0]), np.diag([1e-6, Izz, Izz]))
        model.appendBodyToJoint(jid, I, pin.SE3.Identity())
        parent, X = jid, pin.SE3(np.eye(3), np.array([L[i], 0.0, 0.0]))
    model.addFrame(pin.Frame("tip", parent, 0, X, pin.FrameType.OP_FRAME))
    return model


def test_redundant_finger_tracks_tip_and_internal_velocity():
    """CONTROL(ATTACH(J 2×3, I, fk, nil, finger), ComputedTorque) on a 3-link finger simulated
    here (Pinocchio ABA, semi-implicit Euler, 1 kHz): the fingertip follows a circle and the
    internal velocity ẋ_i = K θ̇ (eq. 4.21) its command ẋ_i,d(t)."""
    model = _three_link()
    chain = OpenChain(model, "tip")
    data = model.createData()
    q = np.array([0.6, 0.7, 0.5])
    v = np.zeros(3)
    tau = np.zeros(3)
    t = [0.0]
    dt = 1e-3

    def rd():
        return State(t[0], q.copy(), v.copy())

    def wr(e):
        tau[:] = e.F

    finger = define(lambda s: chain.M(s.x), lambda s: chain.C(s.x, s.xd), lambda s: chain.N(s.x), rd, wr,
                    names=["j1", "j2", "j3"], name="finger")
    tip = attach(lambda c: chain.jacobian(c.theta, "tip")[:2], None, lambda th: chain.fk(th, "tip")[:2, 3],
                 None, [finger], names=["x", "y"], name="tip")
    assert tip.n_redundant == 1 and tip.dyn_dim == 3
    ct = control(tip, ComputedTorque(Kp=400.0, Kv=40.0, Kv_internal=40.0), name="ct_tip")
    ct.refresh()
    p0 = ct.rd().x.copy()
    R, w = 0.01, 2 * np.pi * 1.0

    def desired(tt):
        c, s = math.cos(w * tt), math.sin(w * tt)
        x = p0 + R * np.array([c - 1.0, s])
        xd = R * w * np.array([-s, c])
        xdd = -R * w * w * np.array([c, s])
        xdi = np.array([0.5 * math.sin(2 * np.pi * 0.5 * tt)])
        return x, xd, xdd, xdi

    K_prev = None
    tip_err, int_err = [], []
    for k in range(2000):
        ct.refresh()
        x, xd, xdd, xdi = desired(t[0])
        ct.wr(Expected(t[0], x, xd, xdd, None, None, xdi, ["x", "y"]))
        ct.tick(t[0])
        # independent oracle: tip from Pinocchio's frame placement, K θ̇ from an SVD of J
        pin.framesForwardKinematics(model, data, q)
        p = data.oMf[model.getFrameId("tip")].translation[:2]
        Jt = pin.computeFrameJacobian(model, data, q, model.getFrameId("tip"), pin.LOCAL_WORLD_ALIGNED)[:2]
        Kn = np.linalg.svd(Jt)[2][2:]
        Ks = null_space_rows(Jt, reference=K_prev)
        K_prev = Ks
        if float(Kn[0] @ Ks[0]) < 0:
            Kn = -Kn
        if t[0] > 0.5:
            tip_err.append(np.linalg.norm(p - x))
            int_err.append(abs(float(Kn[0] @ v) - xdi[0]))
            np.testing.assert_allclose(ct.rd().xdi, Kn @ v, atol=1e-9)
        a = pin.aba(model, data, q, v, tau)
        v = v + dt * a
        q = q + dt * v
        t[0] += dt
    # measured: tip 0.020 mm; internal velocity 0.039 rad/s = the predicted lag of the
    # velocity-only internal law (the controller has no ẍ_i,d to feed forward — Expected carries
    # no internal acceleration): |ẍ_i,d|_max / K_v = 0.5·π / 40 = 0.039 rad/s. Without the
    # internal-motion force Kᵀ F_x,i the error would be the whole command (0.5 rad/s).
    print(f"\ntip error max {max(tip_err) * 1e3:.4f} mm, internal velocity error max {max(int_err):.4f} rad/s")
    assert max(tip_err) < 0.05e-3
    assert max(int_err) < 0.08


# ----------------------------------------------------------------------------- bad input
def test_runner_bad_input():
    with pytest.raises(ValueError, match="unknown hierarchy"):
        run_inprocess("fig4.7", "hold", 0.1)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="duration"):
            run_inprocess("fig4.6", "hold", bad)
    with pytest.raises(ValueError, match="unknown trajectory"):
        run_inprocess("fig4.6", "circle", 0.01)


def test_cli_help_and_errors(tmp_path):
    r = subprocess.run([sys.executable, "-m", "grasp_control.cli.hand_inprocess", "--help"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "--hierarchy" in r.stdout
    r = subprocess.run([sys.executable, "-m", "grasp_control.cli.hand_inprocess", "--duration", "-1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "duration" in r.stderr
    r = subprocess.run([sys.executable, "-m", "grasp_control.cli.hand_inprocess", "--hierarchy", "nope"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "hierarchy" in r.stderr
    js, npz = tmp_path / "m.json", tmp_path / "t.npz"
    r = subprocess.run([sys.executable, "-m", "grasp_control.cli.hand_inprocess", "--hierarchy", "ct_top",
                        "--trajectory", "hold", "--duration", "0.05", "--json", str(js), "--trace", str(npz),
                        "--print-tree"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    import json
    m = json.loads(js.read_text())
    assert m["hierarchy"] == "ct_top" and m["grasp_held"]
    assert np.load(npz)["object_pose"].shape == (50, 3)
    assert "CONTROL(computed_torque" in r.stdout
