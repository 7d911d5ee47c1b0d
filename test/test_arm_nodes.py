"""Topic-level integration test of the SCARA-wall experiment as a node tree (GE-A4 stand-in,
Murray 1990 §3.6, issue 7): ``bringup params/arm_hybrid.yaml`` starts ``arm_control`` (the
hybrid stiffness tree at 1 kHz) and ``sim_bridge`` (scenario scara) in lockstep; ``bag_record``
records the run; the assertions are made on the topics (observer and bag), Fig. 3.2 is drawn from
the bag.

Oracles: MuJoCo's ground truth on /sim/tool_pose and /sim/contacts against the stiffness law's
quasi-static force balance on the wall geometry (K_p e_y + K_v ė_y = f_n n_y, the in-process
test's prediction), the desired trajectory the node publishes, and the in-process runner
(``run_experiment``, tested on its own in test_arm_experiment.py) for the same tree and trajectory.
"""
import re

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from grasp_control_msgs.msg import ContactArray, ExpectedState

import ros_harness
from grasp_control.arm.bag_plot import TOPICS, metrics_from_bag, plot_from_bags
from grasp_control.arm.runner import contact_mask, force_samples, params, run_experiment

pytestmark = pytest.mark.integration
DURATION = 5.0
RECORD = list(TOPICS) + ["/arm/effort_command"]


def _ns(m):
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


@pytest.fixture(scope="module")
def inprocess():
    return run_experiment("hybrid_stiffness", DURATION, t_ramp=1.0)


def test_hybrid_tree_from_bringup_tracks_presses_and_plots_from_the_bag(nodes, observer, tmp_path, inprocess):
    for topic, typ in (("/sim/tool_pose", PoseStamped), ("/sim/contacts", ContactArray),
                       ("/arm_control/desired", ExpectedState)):
        observer.clear(topic)
        observer.subscribe(topic, typ)
    # the recorder subscribes when the topics appear; give it time before the first step
    cfg = yaml.safe_load((ros_harness.REPO / "params" / "arm_hybrid.yaml").read_text())
    cfg["sim_bridge"]["ros__parameters"]["start_delay"] = 3.0
    params_file = tmp_path / "arm_hybrid.yaml"
    params_file.write_text(yaml.safe_dump(cfg))
    bag = tmp_path / "bag"
    rec = nodes("bag_record", "-o", str(bag), *RECORD, name="bag_record")
    logs = tmp_path / "logs"
    up = nodes("bringup", str(params_file), "--duration", str(DURATION), "--json", str(tmp_path / "sum.json"),
               "--log-dir", str(logs), "--quiet", name="bringup")
    assert up.wait(170) == 0, up.stdout()[-2000:] + up.stderr()[-2000:]
    assert rec.stop(10) == 0, rec.stderr()[-2000:]
    m = re.search(r"steps_per_s=([0-9.]+)", (logs / "sim_bridge.out").read_text())
    print(f"lockstep: {m.group(1) if m else '?'} sim steps per wall second (arm_control at 1 kHz of sim time)")
    print(up.stdout())

    # ---- topic level (observer): x tracking against the desired the node published, make/break
    D = {_ns(d): d.position[0] for d in observer.messages("/arm_control/desired")}
    X = [(_ns(p) * 1e-9, p.pose.position.x - D[_ns(p)]) for p in observer.messages("/sim/tool_pose") if _ns(p) in D]
    ex = np.array(X)
    assert ex.shape[0] > 0.5 * DURATION * 1000, f"only {ex.shape[0]} matched pose/desired stamps"
    print(f"topics: max |x - x_d| = {1e3 * np.abs(ex[:, 1]).max():.3f} mm over {ex.shape[0]} stamps")
    assert np.abs(ex[:, 1]).max() < 1e-3
    C = sorted((_ns(c) * 1e-9, any(k.active and k.normal_force > 0 for k in c.contacts))
               for c in observer.messages("/sim/contacts"))
    C = np.array(C)
    steady = C[:, 0] >= 2.0                                 # the x sinusoid at full amplitude
    ic = contact_mask(C[steady, 1].astype(bool), 1e-3)
    assert (np.diff(ic.astype(int)) == -1).sum() >= 1 and (np.diff(ic.astype(int)) == 1).sum() >= 1, \
        "contact was not broken and re-made during the x sinusoid"

    # ---- the bag: the runner's trace and analysis
    tr, met = metrics_from_bag(bag)
    P = params(tr)
    assert tr["law"] == "hybrid_stiffness" and tr["t"][0] < 1.0 and tr["t"][-1] > DURATION - 0.01
    assert np.all(np.diff(tr["t"]) < 1.5e-3), "the bag's trace has gaps"
    sel, fm, fp, fq = force_samples(tr, min_fraction=0.5)
    assert sel.sum() > 1000
    r = fm[sel] / fp[sel]
    print(f"bag: force ratio measured/predicted mean {r.mean():.4f}, range [{r.min():.4f}, {r.max():.4f}] "
          f"over {sel.sum()} samples; x error max in contact {1e3 * met['x_error_max_in_contact_m']:.3f} mm, "
          f"free {1e3 * met['x_error_max_free_m']:.3f} mm; contact intervals {met['contact_intervals_s']}")
    assert abs(r.mean() - 1.0) < 0.03 and np.all(np.abs(r - 1.0) < 0.10), (r.mean(), r.min(), r.max())
    assert fm[sel].max() > 2.2 * P["desired_force"]          # the force follows the penetration
    assert met["x_error_max_in_contact_m"] < 1e-3 and met["x_error_max_free_m"] < 1e-3
    assert 0.3 < met["contact_fraction_steady"] < 0.95

    # ---- the same tree in one process (the same trajectory, gains and MuJoCo model)
    ref = inprocess.trace
    k = np.searchsorted(ref["t"], tr["t"] - 1e-7)
    assert np.allclose(ref["t"][k], tr["t"], atol=1e-9)
    dev = np.abs(ref["tool"][k, :2] - tr["tool"][:, :2]).max()
    print(f"node tree vs in-process runner: max tool (x, y) difference {dev:.3g} m")
    assert dev < 1e-8

    # ---- Fig. 3.2 from the bag
    png, _ = plot_from_bags([bag], tmp_path / "fig_3_2.png")
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000
    keep = ros_harness.REPO / "test_artifacts" / "arm_nodes_fig_3_2.png"
    keep.parent.mkdir(exist_ok=True)
    keep.write_bytes(data)
