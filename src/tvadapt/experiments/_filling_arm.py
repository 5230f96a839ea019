"""The ``filling-arm`` section of ``tvadapt reproduce`` (beyond the paper): its table and figure.

Every controller runs the ``filling-arm`` scenario (a three-link arm whose wrist payload fills
and pours, docs/models.md); the summary gives per-joint peak and RMS errors after settling, the
torque variation per joint (``sum |delta tau| / duration``, the chattering figure) and whether
the estimates stayed in their projection sets; the figure shows the per-joint errors and
torques, the payload mass with the adaptive controllers' estimates of it, and its rate with the
Taylor law's estimated rate coefficient.
"""

from __future__ import annotations

import numpy as np

from ..controllers import _robust, _slotine_li, _taylor_adaptive

ROBUST = _robust.ROBUST.name
SLOTINE_LI = _slotine_li.SLOTINE_LI.name
TAYLOR = _taylor_adaptive.TAYLOR_ADAPTIVE.name

SCENARIO = "filling-arm"


def table(runs: dict, controllers) -> str:
    """Markdown table, one row per controller, per-joint numbers separated by slashes."""
    def per_joint(v, fmt="{:.2e}"):
        return " / ".join("n/a" if x is None else fmt.format(x) for x in v) if v else "n/a"
    lines = ["| controller | peak e settled, joints 1/2/3 (rad) | rms e settled (rad) | torque variation (N m/s) "
             "| peak torque (N m) | estimates in sets | status |",
             "|---|---|---|---|---|---|---|"]
    for c in controllers:
        key = (SCENARIO, c)
        if key not in runs:
            continue
        m = runs[key][1]
        lines.append(f"| {c} | {per_joint(m['peak_error_settled'])} | {per_joint(m['rms_error_settled'])} | "
                     f"{per_joint(m['torque_variation_per_s'], '{:.3g}')} | {per_joint(m['peak_torque'], '{:.1f}')} | "
                     f"{m['estimates_within_sets']} | {m['status']} |")
    return "\n".join(lines) + "\n"


def section(runs: dict, controllers) -> list[str]:
    """The summary.md lines of this section."""
    if not any((SCENARIO, c) in runs for c in controllers):
        return []
    out = ["", "## Beyond the paper: filling-arm", "",
           "A three-link arm in a vertical plane whose wrist container is filled with 3 kg (1-4 s) and poured out "
           "while the wrist tilts (7-9 s); model derived from its Lagrangian (docs/models.md). Errors after the "
           "settle time; per joint 1 / 2 / 3.", "", table(runs, controllers)]
    ta, sl = runs.get((SCENARIO, TAYLOR)), runs.get((SCENARIO, SLOTINE_LI))
    if ta and sl and ta[1]["peak_error_settled"] and sl[1]["peak_error_settled"]:
        ratio = [s / t for s, t in zip(sl[1]["peak_error_settled"], ta[1]["peak_error_settled"], strict=True)]
        out.append("Slotine-Li's peak error over the Taylor law's, per joint: " + " / ".join(f"{r:.2g}" for r in ratio) + "\n")
    return out


def figure(results: dict, path=None):
    """Per-joint errors and torques of every controller; m_p and its estimates; dm_p/dt and the Taylor rate estimate."""
    from ..output import _figures as P
    fig = P._figure((11.0, 10.5))
    axes = fig.subplots(4, 2, sharex=True)
    any_r = next(iter(results.values()))
    t = any_r.t
    n = any_r.q.shape[1]
    order = sorted(results, key=lambda c: c != ROBUST)  # the robust law's chattering torque behind the others
    for name in order:
        r = results[name]
        col = P.controller_colour(name)
        back = name == ROBUST
        for j in range(n):
            axes[j, 0].semilogy(r.t, np.abs(r.e[:, j]), color=col, lw=0.8, label=name)
            axes[j, 1].plot(r.t, r.tau[:, j], color=col, lw=0.4 if back else 0.8, alpha=0.35 if back else 1.0,
                            label=name + (" (chatters; behind)" if back else ""), zorder=1 if back else 2)
    for j in range(n):
        axes[j, 0].set_ylabel(f"$|e_{j + 1}|$ (rad)")
        axes[j, 1].set_ylabel(rf"$\tau_{j + 1}$ (N m)")
        settled = [np.abs(r.e[r.t >= r.scenario.loop.settle_time, j]) for r in results.values()]
        hi = max(x.max() for x in settled if x.size)
        axes[j, 0].set_ylim(hi * 1e-4, hi * 3)
        axes[j, 0].axvspan(0, any_r.scenario.loop.settle_time, color=P.SETTLE_COLOUR, lw=0)
        axes[j, 0].set_title(f"joint {j + 1}: tracking error (grey: before settling)")
        axes[j, 1].set_title(f"joint {j + 1}: applied torque")
    axes[0, 0].legend(fontsize=7, ncol=3, loc="lower right")
    axes[0, 1].legend(fontsize=7, ncol=2, loc="upper left")
    names = any_r.design.model.parameter_names
    k = names.index("m_p")
    ax = axes[3, 0]
    if any_r.phi_true is not None:
        ax.plot(t, any_r.phi_true[:, k], color=P.TRUE_COLOUR, lw=1.5, label="true $m_p$")
    for name, r in results.items():
        if r.design.adapts:
            ax.plot(r.t, r.phi_hat[:, k], color=P.controller_colour(name), lw=0.9, label=rf"$\hat m_p$ {name}")
    ax.set_ylabel("$m_p$ (kg)")
    ax.set_title("payload mass and the adaptive controllers' estimates")
    ax.legend(fontsize=7, loc="upper right")
    ax = axes[3, 1]
    plant = any_r.scenario.plant
    ax.plot(t, plant.phi.values(t, 1)[:, k], color=P.TRUE_COLOUR, lw=1.5, label=r"true $\dot m_p$")
    ta = results.get(TAYLOR)
    if ta is not None and "k1[m_p]" in ta.design.theta_names:
        e = ta.design.theta_names.index("k1[m_p]")
        ax.plot(ta.t, ta.theta[:, e], color=P.controller_colour(TAYLOR), lw=0.9,
                label=rf"$\hat k_1[m_p]$ {TAYLOR}")
    ax.set_ylabel(r"$\dot m_p$ (kg/s)")
    ax.set_title("payload rate and the Taylor law's rate coefficient")
    ax.legend(fontsize=7, loc="upper right")
    for a in axes[3]:
        a.set_xlabel(P._TIME)
    fig.suptitle("filling-arm: every controller (beyond the paper)")
    return P._save(fig, path) if path is not None else fig
