"""Write src/tvadapt/scenarios/builtin/hand-made/panda-pick-place.toml: the Panda's pick-and-place, its gains by the stated rule.

    PYTHONPATH=src python tools/panda_pick_place.py > src/tvadapt/scenarios/builtin/hand-made/panda-pick-place.toml

Every number of the scenario comes from here (the trajectory, the payload, the friction) or from the rule of
tvadapt.scenarios._for_model.gains_by_rule (docs/models.md); tests/test_panda.py recomputes the gains with it. The
built-in panda-pick-place carries the designs `tvadapt design` made from this file for every controller (its comments
give the command; docs/design.md); this file is its "before" (tvadapt.experiments.study.hand_made("panda-pick-place")).
"""

from __future__ import annotations

import re
import sys

import tomli_w

from tvadapt.models import get_model
from tvadapt.scenarios._for_model import gains_by_rule
from tvadapt.scenarios._schema import Ramp, Signal
from tvadapt.scenarios._signals import SineBank

W0, TS, DURATION, INTERVAL = 100.0, 0.001, 10.0, 0.05
NOMINAL_FACTOR = 0.9  # the controllers' model: every base parameter of the arm 10% low (a CAD model's error)
SET_WIDTH = 3.0  # the arm's sets: nominal +- 3 |nominal| (the estimates wander: a base parameter absorbs what it can)
# the model parameters' gains follow their sets (gains_by_rule's half_width); "equal" is the rule's equal share, which
# gives the weakly excited parameters with small sets gains that throw them across their sets at every sample
# (tools/panda_gain_rules.py compares the two)
GAIN_RULE = "sets"
# joint-space waypoints (rad), inside the URDF's limits: ready pose, above the pick, above the place
HOME = (0.0, -0.5, 0.0, -2.2, 0.0, 1.7, 0.785)
PICK = (0.55, 0.15, 0.1, -1.9, 0.05, 2.05, 0.785)
PLACE = (-0.6, 0.25, -0.1, -1.75, -0.05, 2.0, 0.3)
MOVES = ((1.0, 2.0, HOME, PICK), (3.5, 2.5, PICK, PLACE), (6.5, 2.0, PLACE, HOME))  # (start, duration, from, to)
PAYLOAD_MASS, GRASP, RELEASE, HANDOVER = 2.5, 3.0, 6.0, 0.2  # kg, s, s, s
# joint friction the controllers do not know: of the order identified for the Panda (Gaz et al., RA-L 2019)
VISCOUS = (0.6, 0.6, 0.6, 0.6, 0.25, 0.25, 0.25)
COULOMB = (0.8, 0.8, 0.8, 0.8, 0.35, 0.35, 0.35)


def desired() -> list[dict]:
    out = []
    for a in range(7):
        ramps = [{"start": s, "duration": d, "change": round(b[a] - f[a], 10)} for s, d, f, b in MOVES if b[a] != f[a]]
        out.append({"offset": HOME[a], "ramps": ramps})
    return out


def payload() -> dict:
    return {"offset": 0.0, "ramps": [{"start": GRASP, "duration": HANDOVER, "change": PAYLOAD_MASS},
                                     {"start": RELEASE, "duration": HANDOVER, "change": -PAYLOAD_MASS}]}


def _sig(d):
    return Signal(offset=d["offset"], ramps=tuple(Ramp(**r) for r in d["ramps"]))


def design(model=None, rule: str = GAIN_RULE) -> dict:
    """Nominal values, gains, sets and the robust law's bounds, by the rule (``rule``: "sets" or "equal", the share
    of each joint's adaptation stiffness among the parameters, gains_by_rule)."""
    model = model or get_model("panda")
    names = model.parameter_names
    arm = [k for k in names if k != "m_p"]
    phi0 = dict(zip(names, model.phi0, strict=True))
    nominal = {k: float(NOMINAL_FACTOR * phi0[k]) for k in arm} | {"m_p": 0.0}
    bank = SineBank([_sig(d) for d in desired()])
    peak_rate = 15.0 / 8.0 * PAYLOAD_MASS / HANDOVER  # sup |S'| = 15/8 of a quintic ramp
    sets = {k: {"centre": [nominal[k]], "half_width": [SET_WIDTH * max(abs(nominal[k]), 1e-9)]} for k in arm}
    sets["m_p"] = {"centre": [PAYLOAD_MASS / 2, 0.0], "half_width": [PAYLOAD_MASS, 2.0 * peak_rate]}
    if rule not in ("sets", "equal"):
        raise ValueError(f"rule must be 'sets' or 'equal', got {rule!r}")
    half_width = {k: sets[k]["half_width"][0] for k in names} if rule == "sets" else None
    g = gains_by_rule(model, bank, nominal, W0, TS, DURATION, INTERVAL, {"m_p": 2}, half_width=half_width)
    for a in range(7):
        sets[f"fv{a + 1}"] = {"centre": [0.0], "half_width": [4.0 * VISCOUS[a]]}
        sets[f"fc{a + 1}"] = {"centre": [0.0], "half_width": [4.0 * COULOMB[a]]}
        sets[f"d{a + 1}"] = {"centre": [0.0], "half_width": [4.0 * (COULOMB[a] + VISCOUS[a] * 2.0) + 5.0]}
    return {"Kv": [float(v) for v in g["Kv"]], "Lambda": [float(v) for v in g["Lambda"]], "interval": INTERVAL,
            "order": {"m_p": 2}, "disturbance_order": 0, "reset": "recentre", "robust": "bounds", "friction": "estimate",
            "friction_sign": "dqr", "eps": 0.1, "q_exponent": 8.0, "nominal": nominal,
            "initial": {"m_p": [0.0, 0.0]},
            "parameter_error": {k: float(abs(phi0[k] - nominal[k])) for k in arm} | {"m_p": PAYLOAD_MASS},
            "parameter_rate": {k: 0.0 for k in arm} | {"m_p": peak_rate},
            "disturbance_bound": [float(c + 2.0 * v) for c, v in zip(COULOMB, VISCOUS, strict=True)],
            "gamma": {k: [float(x) for x in v] for k, v in g["gamma"].items()}, "sets": sets}


HEADER = f"""# The rule-made gains that the built-in panda-pick-place carried before it carried designs from `tvadapt design`
# (docs/design.md), as the rule below computes them (tests/test_panda.py holds this file to it); kept as the base the
# designs were made from (their command ran on it) and as docs/design.md's "before" column:
#   tvadapt run src/tvadapt/scenarios/builtin/hand-made/panda-pick-place.toml --controller NAME
#
# Beyond the paper: a Franka Emika Panda (example-robot-data's URDF, read by tvadapt.models._urdf_chain; the
# fingers locked) picks up a {PAYLOAD_MASS} kg box and puts it down. Written by tools/panda_pick_place.py; every number is
# explained there and in docs/models.md ("Your robot from a URDF").
#
# Plant: model "panda", phi = the 43 base parameters of the arm and the payload's mass m_p (held at the tool centre
# point, its centre of mass offset (3, -2, 4) cm), phi = phi0 + B m_p. m_p rises to {PAYLOAD_MASS} kg over
# {GRASP}-{GRASP + HANDOVER} s (the grasp) and falls to 0 over {RELEASE}-{RELEASE + HANDOVER} s (the release), quintic
# ramps. Joint friction (viscous, Coulomb) the controllers do not know; the URDF's torque limits; 1 kHz control.
# Trajectory: quintic joint-space moves ready pose -> pick (1-3 s), pick -> place (3.5-6 s), place -> ready (6.5-8.5 s).
#
# Gains by the rule of tvadapt.scenarios._for_model.gains_by_rule with w0 = {W0} rad/s (w0 Ts = {W0 * TS}): I_a =
# 1/(M^-1)_aa at q_d(0), Kv_a = 2 I_a w0, Lambda = w0/4; the 44 model parameters' gains follow their sets (half-widths
# sigma_j): Gamma_j = g0 sigma_j^2, g0 = min_a (n_a / m_a) I_a w0^2 / sum_j sigma_j^2 Y_aj^2 (Y_aj the RMS of Y1's
# column along q_d, n_a of the m_a estimates on joint a model parameters), the friction estimates'
# I_a w0^2 / m_a shares as before; Gamma_k1 = 3 Gamma_k0 / T^2 for m_p's rate (T = {INTERVAL} s). The controllers' model has every
# arm parameter {round((1 - NOMINAL_FACTOR) * 100)}% low and no payload; sets centred on it with half-width {SET_WIDTH} |nominal|; m_p within
# [{-PAYLOAD_MASS / 2}, {1.5 * PAYLOAD_MASS}] kg, its rate within twice its peak.
"""


def scenario_dict(rule: str = GAIN_RULE) -> dict:
    gains = design(rule=rule)
    return {
        "name": "panda-pick-place",
        "description": f"Franka Panda (URDF): picks up a {PAYLOAD_MASS} kg box with an offset centre of mass at {GRASP} s, "
                       f"puts it down at {RELEASE} s; unknown friction, 1 kHz",
        "seed": 0, "controller": "taylor-adaptive",
        "plant": {"model": "panda", "viscous": list(VISCOUS), "coulomb": list(COULOMB), "q0": list(HOME),
                  "dq0": [0.0] * 7, "physical": {"m_p": payload()}},
        "loop": {"duration": DURATION, "Ts": TS, "substep": TS, "settle_time": 1.0,
                 "torque_limit": [float(x) for x in get_model("panda").torque_limit]},
        "control": {"desired": desired(), "gains": gains},
        "controllers": {"robust": {"friction": "known", "friction_sign": "dq"},
                        # the ablation with a constant-velocity disturbance model: gentle rate gains, G1 = 2 G0 (the
                        # filling arm's choice, a 0.5 s rate time constant)
                        "slotine-li-bias-rate": {"gamma": {f"d{a + 1}": [g0[0], 2.0 * g0[0]] for a, g0 in
                                                           enumerate(gains["gamma"][f"d{a + 1}"] for a in range(7))}}},
    }


def _inline_arrays(text: str) -> str:
    """tomli_w writes one number per line; arrays of numbers on one line read better."""
    return re.sub(r"\[\n((?:    [-+0-9.eE]+,\n)+)\]",
                  lambda m: "[" + ", ".join(x.strip().rstrip(",") for x in m.group(1).splitlines()) + "]", text)


if __name__ == "__main__":
    sys.stdout.write(HEADER + "\n" + _inline_arrays(tomli_w.dumps(scenario_dict())))
