"""The ``panda-pick-place`` section of ``tvadapt reproduce`` (beyond the paper): end-effector errors, table, figure.

Every controller runs ``panda-pick-place`` (a Franka Panda from its URDF picks up a 2.5 kg box and puts it down,
docs/models.md). What a roboticist reads: the tool centre point's position error in mm (forward kinematics of the
measured against the desired joint angles, :meth:`tvadapt.models._urdf_chain.ChainModel.link_position`), its peak in
the 0.5 s after the grasp starts and after the release starts, and after the settle time; the joint errors; the
adaptive controllers' estimate of the payload's mass against the truth.
"""

from __future__ import annotations

import numpy as np

from ..controllers import _robust, _slotine_li, _taylor_adaptive

ROBUST = _robust.ROBUST.name
SLOTINE_LI = _slotine_li.SLOTINE_LI.name
TAYLOR = _taylor_adaptive.TAYLOR_ADAPTIVE.name

SCENARIO = "panda-pick-place"
MUJOCO = "panda-pick-place-mujoco"  # the same on the MuJoCo plant from the same URDF (tvadapt.reproduce)
TCP = "panda_hand_tcp"
WINDOW = 0.5  # s after the grasp's and the release's start


def events(sc) -> tuple[float, float]:
    """(grasp start, release start): the starts of the payload mass's two ramps."""
    ramps = sc.plant_spec.physical["m_p"].ramps
    return float(ramps[0].start), float(ramps[1].start)


def ee_error_mm(result) -> np.ndarray:
    """|p_tcp(q) - p_tcp(q_d)| in mm at every sample."""
    model = result.scenario.plant.model
    return 1e3 * np.linalg.norm(model.link_position(result.q, TCP) - model.link_position(result.qd, TCP), axis=1)


def ee_metrics(result) -> dict:
    """Peak end-effector error (mm) in the 0.5 s after the grasp and after the release, and after settling."""
    e, t = ee_error_mm(result), result.t
    grasp, release = events(result.scenario)
    settle = result.scenario.loop.settle_time

    def peak(lo, hi):
        sel = (t >= lo) & (t < hi)
        return float(e[sel].max()) if sel.any() else float("nan")
    return {"ee_peak_after_grasp_mm": peak(grasp, grasp + WINDOW), "ee_peak_after_release_mm": peak(release, release + WINDOW),
            "ee_peak_settled_mm": peak(settle, np.inf), "ee_rms_settled_mm": float(np.sqrt(np.mean(e[t >= settle] ** 2)))}


def _in_limits(result) -> bool:
    lim = np.asarray(result.scenario.loop.torque_limit, float)
    return bool(np.all(np.abs(result.tau) <= lim * (1 + 1e-12)))


def table(runs: dict, controllers, scenario: str = SCENARIO) -> str:
    lines = ["| controller | peak EE error, 0.5 s after grasp (mm) | after release (mm) | after settling (mm) "
             "| rms after settling (mm) | peak joint error settled (rad) | estimates in sets | torques within limits | status |",
             "|---|---|---|---|---|---|---|---|---|"]
    for c in controllers:
        if (scenario, c) not in runs:
            continue
        r, m = runs[(scenario, c)]
        e = ee_metrics(r)
        pe = max(m["peak_error_settled"]) if m["peak_error_settled"] else float("nan")
        lines.append(f"| {c} | {e['ee_peak_after_grasp_mm']:.3g} | {e['ee_peak_after_release_mm']:.3g} | "
                     f"{e['ee_peak_settled_mm']:.3g} | {e['ee_rms_settled_mm']:.3g} | {pe:.2e} | {m['estimates_within_sets']} | "
                     f"{_in_limits(r)} | {m['status']} |")
    return "\n".join(lines) + "\n"


def section(runs: dict, controllers) -> list[str]:
    if not any((SCENARIO, c) in runs for c in controllers):
        return []
    out = ["", "## Beyond the paper: panda-pick-place", "",
           "A Franka Panda (example-robot-data's URDF, tvadapt's own recursive regressor, 43 base parameters and the "
           "payload mass) picks up a 2.5 kg box with an offset centre of mass (grasp over 3.0-3.2 s) and puts it down "
           "(6.0-6.2 s); unknown joint friction, the URDF's torque limits, 1 kHz; every controller's gains designed by "
           "`tvadapt design` on the built-in plant (budget 200, scored at the tool centre point; slotine-li keeps the "
           "rule's gains, its design not being accepted; docs/design.md), the same gains on both plants. End-effector "
           "(tool centre point) position error from the joint angles.", ""]
    for scenario, plant in ((SCENARIO, "the built-in plant (tvadapt's RK4 on the recursion)"),
                            (MUJOCO, "the MuJoCo plant (MuJoCo's RK4 on the same URDF; Coulomb friction its frictionloss "
                                     "constraint)")):
        if not any((scenario, c) in runs for c in controllers):
            continue
        out += [f"On {plant}:", "", table(runs, controllers, scenario)]
        ta, sl = runs.get((scenario, TAYLOR)), runs.get((scenario, SLOTINE_LI))
        if ta and sl:
            a, b = ee_metrics(ta[0]), ee_metrics(sl[0])
            out.append(f"Slotine-Li's peak end-effector error over the Taylor law's in the 0.5 s after the grasp: "
                       f"{b['ee_peak_after_grasp_mm'] / a['ee_peak_after_grasp_mm']:.2g}; after the release: "
                       f"{b['ee_peak_after_release_mm'] / a['ee_peak_after_release_mm']:.2g}\n")
    return out


def figure(results: dict, path=None):
    """Joint errors, the end-effector error in mm with the grasp and release marked, the payload mass estimates."""
    from ..output import _figures as P
    fig = P._figure((11.0, 9.0))
    axes = fig.subplots(3, 1, sharex=True)
    any_r = next(iter(results.values()))
    grasp, release = events(any_r.scenario)
    for name in sorted(results, key=lambda c: c != ROBUST):
        r = results[name]
        col = P.controller_colour(name)
        axes[0].semilogy(r.t, np.abs(r.e).max(axis=1), color=col, lw=0.8, label=name)
        axes[1].semilogy(r.t, ee_error_mm(r), color=col, lw=0.8, label=name)
    names = any_r.design.model.parameter_names
    k = names.index("m_p")
    ax = axes[2]
    if any_r.phi_true is not None:
        ax.plot(any_r.t, any_r.phi_true[:, k], color=P.TRUE_COLOUR, lw=1.5, label="true $m_p$")
    for name, r in results.items():
        if r.design.adapts:
            ax.plot(r.t, r.phi_hat[:, k], color=P.controller_colour(name), lw=0.9, label=rf"$\hat m_p$ {name}")
    for a in axes:
        for t0 in (grasp, release):
            a.axvspan(t0, t0 + 0.2, color="0.85", lw=0)
            a.axvline(t0, color="0.5", lw=0.6, ls="--")
        a.axvspan(0, any_r.scenario.loop.settle_time, color=P.SETTLE_COLOUR, lw=0)
    for t0, what in ((grasp, "grasp"), (release, "release")):
        axes[0].annotate(what, (t0, 1), xycoords=("data", "axes fraction"), xytext=(2, -10), textcoords="offset points",
                         fontsize=8)
    axes[0].set_ylabel(r"$\max_j |e_j|$ (rad)")
    axes[0].set_title("largest joint error (grey bands: grasp and release, 0.2 s each)")
    axes[1].set_ylabel("end-effector error (mm)")
    axes[1].set_title("tool centre point position error")
    ax.set_ylabel("$m_p$ (kg)")
    ax.set_title("payload mass and the adaptive controllers' estimates")
    ax.set_xlabel(P._TIME)
    axes[0].legend(fontsize=7, ncol=3, loc="lower right")
    ax.legend(fontsize=7, loc="upper right")
    fig.suptitle("panda-pick-place: every controller (beyond the paper)")
    return P._save(fig, path) if path is not None else fig
