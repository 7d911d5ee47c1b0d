"""Fig. 3.2 of Murray (1990) redrawn from the SCARA-wall runs: position and force over time for
the hybrid stiffness law and the Raibert–Craig law, contact intervals shaded (matplotlib Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from grasp_control.arm.runner import contact_mask, fit_runaway, moving_average, params, predicted_normal_force

__all__ = ["plot_fig_3_2"]

_HS, _RC = "tab:blue", "tab:red"


def _shade(ax, t, mask, color, alpha, label=None):
    m = np.asarray(mask, bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], m.astype(int), [0]])))
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color=color, alpha=alpha, lw=0,
                   label=label if k == 0 else None)


def plot_fig_3_2(traces: dict, path, title: str | None = None) -> Path:
    """Write the figure to ``path`` (PNG). ``traces`` maps a law name ('hybrid_stiffness',
    'raibert_craig') to its run trace (:func:`grasp_control.arm.runner.run_experiment`)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not traces:
        raise ValueError("plot_fig_3_2: no traces given")
    first = next(iter(traces.values()))
    P = params(first)
    x0 = float(first["desired"][0, 0])
    y0 = P["y_expected"]
    fig, axes = plt.subplots(4, 1, figsize=(11, 11), sharex=True,
                             gridspec_kw=dict(height_ratios=[1.0, 1.4, 1.4, 0.8]))
    ax_x, ax_y, ax_f, ax_e = axes
    colors = {"hybrid_stiffness": _HS, "raibert_craig": _RC}
    labels = {"hybrid_stiffness": "hybrid stiffness (3.21)", "raibert_craig": "Raibert–Craig"}
    hs = traces.get("hybrid_stiffness")
    if hs is not None:          # shade the hybrid run's contact intervals in every panel
        ic = contact_mask(hs["in_contact"], P["dt"])
        for k, ax in enumerate(axes):
            _shade(ax, hs["t"], ic, _HS, 0.10, "hybrid in contact" if k == 2 else None)
    rc = traces.get("raibert_craig")
    if rc is not None:
        icr = contact_mask(rc["in_contact"], P["dt"]) & rc["wall_present"].astype(bool)
        _shade(ax_f, rc["t"], ~icr, _RC, 0.08, "Raibert–Craig out of contact")
    rel = P["release_time"]

    t_d = first["t"]
    ax_x.plot(t_d, 1e3 * (first["desired"][:, 0] - x0), "k--", lw=1.2, label="x desired")
    for law, tr in traces.items():
        c = colors.get(law, "tab:gray")
        ax_x.plot(tr["t"], 1e3 * (tr["tool"][:, 0] - x0), color=c, lw=1.0, label=f"x, {labels.get(law, law)}")
        ax_y.plot(tr["t"], 1e3 * (tr["tool"][:, 1] - y0), color=c, lw=1.4, label=f"y, {labels.get(law, law)}")
        ax_e.plot(tr["t"], 1e3 * (tr["tool"][:, 0] - tr["desired"][:, 0]), color=c, lw=1.0,
                  label=labels.get(law, law))
        n = max(1, int(round(0.02 / P["dt"])))
        ax_f.plot(tr["t"], tr["normal_force"], color=c, lw=0.4, alpha=0.35)
        ax_f.plot(tr["t"], moving_average(tr["normal_force"], n), color=c, lw=1.5,
                  label=f"wall normal force, {labels.get(law, law)} (20 ms mean; raw faint)")
    ax_x.set_ylabel("x − x₀ (mm)")
    ax_x.legend(loc="upper right", fontsize=8, ncol=3)

    wall_y = first["wall_y"]
    present = first["wall_present"].astype(bool)
    ax_y.plot(t_d[present], 1e3 * (wall_y[present] - y0), color="0.35", lw=1.0, ls="-.",
              label="wall at the tool's x (tool-centre y)")
    ax_y.plot(t_d, 1e3 * (first["desired"][:, 1] - y0), "k--", lw=1.2,
              label=f"y commanded (Δ = {1e3 * P['penetration']:.0f} mm past the expected surface)")
    ax_y.axhline(0.0, color="0.6", lw=0.8, ls=":", label="expected (unrotated) surface")
    ymax = 1e3 * P["penetration"] * 4
    ax_y.set_ylim(-1e3 * (P["y_cmd"] - y0) - 6, max(ymax, 15))
    ax_y.set_ylabel("y − y_expected (mm)")
    ax_y.legend(loc="upper left", fontsize=8, ncol=2)

    if hs is not None:
        fp = moving_average(predicted_normal_force(hs), max(1, int(round(0.02 / P["dt"]))))
        fp[~hs["wall_present"].astype(bool)] = np.nan
        ax_f.plot(hs["t"], fp, "k:", lw=1.3, label="hybrid predicted (K_p e_y + K_v ė_y)/n_y, tool on the wall")
    ax_f.set_ylabel("normal force (N)")
    fmax = max(float(np.percentile(tr["normal_force"], 99.8)) for tr in traces.values())
    ax_f.set_ylim(0, 1.25 * max(fmax, P["desired_force"]))
    ax_f.legend(loc="upper left", fontsize=8)

    ax_e.axhline(1.0, color="0.5", lw=0.8, ls=":")
    ax_e.axhline(-1.0, color="0.5", lw=0.8, ls=":", label="±1 mm")
    ax_e.set_ylabel("x error (mm)")
    ax_e.set_xlabel("t (s)")
    ax_e.legend(loc="upper right", fontsize=8, ncol=3)

    for ax in axes:
        if np.isfinite(rel):
            ax.axvline(rel, color="k", lw=1.0)
        ax.grid(alpha=0.3)
    if np.isfinite(rel):
        ax_y.annotate("wall removed", (rel, ax_y.get_ylim()[1]), xytext=(4, -12), textcoords="offset points",
                      fontsize=8)
    if rc is not None and np.isfinite(params(rc)["release_time"]) and rc["t"][-1] > params(rc)["release_time"] + 0.1:
        # the run-away leaves the panel within ~0.1 s: say where it went and how fast (§3.6)
        rel_rc = params(rc)["release_time"]
        a, _ = fit_runaway(rc, rel_rc)
        k0 = int(np.searchsorted(rc["t"], rel_rc))
        dy = 1e3 * (rc["tool"][-1, 1] - rc["tool"][k0, 1])
        ax_y.annotate(f"Raibert–Craig accelerates away:\nÿ = {a:.3f} m/s² (fit),\n"
                      f"+{dy:.0f} mm in {rc['t'][-1] - rel_rc:.2f} s",
                      (rel_rc, ax_y.get_ylim()[1]), textcoords="offset points", fontsize=8, color=_RC, va="top",
                      **(dict(xytext=(-6, -4), ha="right") if rel_rc > 0.5 * float(t_d[-1]) else
                         dict(xytext=(6, -20), ha="left")))
    fig.suptitle(title or (f"SCARA-wall (GE-A4 stand-in, §3.6): wall rotated 3°, x sinusoid "
                           f"{1e3 * P['amplitude']:.0f} mm / {P['frequency']:g} Hz, K_p = {P['Kp']:.0f} N/m, "
                           f"F_des = {P['desired_force']:g} N"), fontsize=11)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
