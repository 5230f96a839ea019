"""panda-pick-place under the two shares of the gain rule, for the Taylor law and Slotine–Li alike (docs/models.md).

    PYTHONPATH=src python tools/panda_gain_rules.py [builtin|mujoco ...]
    PYTHONPATH=src python tools/panda_gain_rules.py ablations
    PYTHONPATH=src python tools/panda_gain_rules.py w0 70 140 200

"equal": each joint's adaptation stiffness I_a w0^2 shared equally by the estimates acting on it (gains_by_rule
without half_width; the scenario shipped before); "sets": the model parameters' share split in proportion to
sigma_j^2 Y_aj^2 (gains_by_rule's half_width, the rule-made scenario, scenarios/builtin/hand-made/panda-pick-place.toml:
the built-in one carries `tvadapt design`'s designs made from it). Per run: the tool centre point's peak error (mm)
in the 0.5 s after the grasp and after the release and after settling, its rms after settling, where the peak after
settling is (the time), and the share of samples at which the 44-estimate arm group ends on its set's boundary.
``ablations``: the rule-made Taylor law changed one thing at a time (where its peak after settling comes from);
``w0 ...``: both laws on both plants with the shipped rule at other w0.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import tvadapt
from tvadapt.controllers._build import build_design
from tvadapt.equations._projection import projection_function
from tvadapt.experiments._pick_place import ee_error_mm, ee_metrics
from tvadapt.scenarios._io import _from_dict, with_settings

sys.path.insert(0, str(Path(__file__).resolve().parent))
import panda_pick_place as tool  # noqa: E402

MUJOCO = {"plant.simulator": "mujoco", "plant.mjcf": "from-urdf", "plant.mujoco_bodies": {"payload": "m_p"}}


def boundary_share(r, controller: str) -> float:
    D = build_design(r.scenario, controller, r.scenario.plant)
    idx = np.flatnonzero(D.group == 0)
    th = np.asarray(r.theta)[:, idx]
    P = np.array([projection_function(x, D.centre[idx], D.half_width[idx], D.eps[0], D.q_exp[0]) for x in th])
    return float(np.mean(P > 1.0 - 1e-6))


def main(plants) -> None:
    print("| plant | rule | controller | after grasp (mm) | after release (mm) | after settling (mm) | at t (s) "
          "| rms settled (mm) | arm group on its boundary |")
    print("|---|---|---|---|---|---|---|---|---|")
    for plant in plants:
        for rule in ("equal", "sets"):
            sc = _from_dict(tool.scenario_dict(rule), "panda-pick-place")
            if plant == "mujoco":
                sc = with_settings(sc, MUJOCO)
            for c in ("taylor-adaptive", "slotine-li"):
                r = tvadapt.simulate(sc, c)
                e, t = ee_error_mm(r), r.t
                m = ee_metrics(r)
                late = t >= sc.loop.settle_time
                at = float(t[late][np.argmax(e[late])])
                print(f"| {plant} | {rule} | {c} | {m['ee_peak_after_grasp_mm']:.3g} | {m['ee_peak_after_release_mm']:.3g} "
                      f"| {m['ee_peak_settled_mm']:.3g} | {at:.2f} | {m['ee_rms_settled_mm']:.3g} | "
                      f"{boundary_share(r, c):.0%} |", flush=True)


def ablations() -> None:
    """The Taylor law's peak after settling on the built-in plant, the rule-made design changed one thing at a time."""
    sc = _from_dict(tool.scenario_dict(), "panda-pick-place")
    g = sc.control.gains.gamma["m_p"]
    runs = (("rule-made", "taylor-adaptive", {}), ("rule-made", "slotine-li", {}),
            ("robust term off", "taylor-adaptive", {"control.gains.robust": "off"}),
            ("robust term off, p = 1 on m_p", "taylor-adaptive",
             {"control.gains.robust": "off", "control.gains.order.m_p": 1, "control.gains.gamma.m_p": [g[0]],
              "control.gains.initial.m_p": [0.0], "control.gains.sets.m_p.centre": [1.25],
              "control.gains.sets.m_p.half_width": [2.5]}),
            ("m_p's rate gain / 10", "taylor-adaptive", {"control.gains.gamma.m_p": [g[0], g[1] / 10]}),
            ("m_p's rate gain / 100", "taylor-adaptive", {"control.gains.gamma.m_p": [g[0], g[1] / 100]}),
            ("reset = hold", "taylor-adaptive", {"control.gains.reset": "hold"}))
    print("| change | controller | after grasp (mm) | after release (mm) | after settling (mm) | at t (s) |")
    print("|---|---|---|---|---|---|")
    for label, c, settings in runs:
        r = tvadapt.simulate(with_settings(sc, settings) if settings else sc, c)
        e, t, m = ee_error_mm(r), r.t, ee_metrics(r)
        late = t >= sc.loop.settle_time
        print(f"| {label} | {c} | {m['ee_peak_after_grasp_mm']:.3g} | {m['ee_peak_after_release_mm']:.3g} | "
              f"{m['ee_peak_settled_mm']:.3g} | {float(t[late][np.argmax(e[late])]):.2f} |", flush=True)


def bandwidths(w0s) -> None:
    """Both laws on both plants with the shipped rule at other w0 (the rule's one tuning number, w0 Ts <= 0.2)."""
    print("| w0 (rad/s) | plant | controller | after grasp (mm) | after release (mm) | after settling (mm) | at t (s) |")
    print("|---|---|---|---|---|---|---|")
    shipped = tool.W0
    try:
        for w0 in w0s:
            tool.W0 = w0
            sc = _from_dict(tool.scenario_dict(), "panda-pick-place")
            for plant in ("builtin", "mujoco"):
                s2 = with_settings(sc, MUJOCO) if plant == "mujoco" else sc
                for c in ("taylor-adaptive", "slotine-li"):
                    r = tvadapt.simulate(s2, c)
                    e, t, m = ee_error_mm(r), r.t, ee_metrics(r)
                    late = t >= sc.loop.settle_time
                    print(f"| {w0:g} | {plant} | {c} | {m['ee_peak_after_grasp_mm']:.3g} | {m['ee_peak_after_release_mm']:.3g} "
                          f"| {m['ee_peak_settled_mm']:.3g} | {float(t[late][np.argmax(e[late])]):.2f} |", flush=True)
    finally:
        tool.W0 = shipped


if __name__ == "__main__":
    if sys.argv[1:2] == ["w0"]:
        bandwidths([float(x) for x in sys.argv[2:]])
    elif sys.argv[1:] == ["ablations"]:
        ablations()
    else:
        main(sys.argv[1:] or ["builtin", "mujoco"])
