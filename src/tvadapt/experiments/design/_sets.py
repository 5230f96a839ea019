"""Projection sets (12), derivative bounds and the robust controller's bounds, from what the scenario states.

Every size comes from :class:`.knowledge.Knowledge` (the plant's signals, or the ranges stated):

- a parameter's value ``k0``: centred on the nominal value, half width
  ``SET_MARGIN (CENTRE_OFF |nominal| + spread)``: the truth stays inside P <= 0 (13) even when
  the centre is off by ``CENTRE_OFF`` (30%, the design's margin runs);
- its rates ``k_i`` (i >= 1): centred on 0, half width ``2 sup|phi^(i)| / i!`` (the study's "about
  twice", docs/recommendation.md);
- the disturbance coefficients ``l_j``: centred on 0, half width ``2 sup|d^(j)| / j!`` plus the
  model error the polynomial absorbs, ``CENTRE_OFF`` times the nominal model's peak torque along
  the trajectory, times ``w0^j / j!`` (its rates at the loop's bandwidth);
- friction: estimated when the plant has some, centred on 0 with half width ``3 f + FRICTION_FLOOR``;
- c_p and c_r: ``sup|phi^(p)|`` and ``sup|d^(r)|`` (the residue bounds (5), (7), (9));
- the robust controller (22): ``parameter_error = spread + CENTRE_OFF |nominal|``,
  ``parameter_rate = sup|phi'|``, ``disturbance_bound = sup|d|``.

Then *checked along a run* (:func:`widen`): a set whose estimates reach ``EDGE`` of its half width
in the design's run is doubled and the run made again, up to ``WIDEN_TRIES`` times; what was
widened is stated in the file.
"""

from __future__ import annotations

from math import factorial

from ...controllers._registry import family

CENTRE_OFF = 0.3
SET_MARGIN = 1.5
FRICTION_FLOOR = 0.1
EDGE = 0.95
WIDEN_TRIES = 3


def _floor(x: float, scale: float) -> float:
    return max(float(x), 1e-6 * max(1.0, abs(scale)), 1e-9)


def sets_table(controller, know, choice, w0: float, r: int) -> dict:
    """sets, derivative bounds, friction, nominal and robust bounds of ``controller``'s [controllers.NAME] table (a name
    or a Family: the sets where it adapts, the bounds its robust term reads)."""
    fam = family(controller)
    names = list(know.model.parameter_names)
    n = know.model.n
    t: dict = {"nominal": dict(know.nominal)}
    has_friction = any(fv > 0 or fc > 0 for fv, fc in know.friction)
    if fam.adaptive:
        sets = {}
        for k in names:
            p = choice.order.get(k, 1) if fam.taylor_orders else 1
            nom = know.nominal[k]
            hw = [_floor(SET_MARGIN * (CENTRE_OFF * abs(nom) + know.spread[k]), nom)]
            hw += [_floor(2.0 * know.rate[k][i] / factorial(i), nom) for i in range(1, p)]
            sets[k] = {"centre": [nom] + [0.0] * (p - 1), "half_width": hw}
        if has_friction:
            for a, (fv, fc) in enumerate(know.friction):
                sets[f"fv{a + 1}"] = {"centre": [0.0], "half_width": [3.0 * fv + FRICTION_FLOOR]}
                sets[f"fc{a + 1}"] = {"centre": [0.0], "half_width": [3.0 * fc + FRICTION_FLOOR]}
        for a in range(n):
            if r == 0:
                continue
            rr = 1 if fam.rate_state else r  # its rate state has no set (B4)
            model_error = CENTRE_OFF * know.feedforward[a]
            hw = [_floor(2.0 * know.dist[a][j] / factorial(j) + model_error * w0 ** j / factorial(j), 1.0) for j in range(rr)]
            sets[f"d{a + 1}"] = {"centre": [0.0] * rr, "half_width": hw}
        t["sets"] = sets
        t["initial"] = {}
    t["friction"] = "estimate" if has_friction and fam.adaptive else ("known" if has_friction else "none")
    if fam.robust == "taylor":
        t["robust"] = "bounds"
        t["derivative_bound"] = {k: float(know.rate[k][choice.order.get(k, 1)]) if choice.order.get(k, 1) < len(know.rate[k]) else 0.0
                                 for k in names}
        t["disturbance_derivative_bound"] = [float(know.dist[a][r]) for a in range(n)]
    if fam.robust == "worst-case":
        t["robust"] = "bounds"
        t["parameter_error"] = {k: float(know.spread[k] + CENTRE_OFF * abs(know.nominal[k])) for k in names}
        t["parameter_rate"] = {k: float(know.rate[k][1]) for k in names}
        t["disturbance_bound"] = [float(know.dist[a][0]) for a in range(n)]
    return t


def widen(table: dict, excursion: dict, controller) -> list[str]:
    """Double the half widths of every group whose estimates reached ``EDGE``; return what was widened.

    ``excursion``: metrics.json's ``estimate_excursion`` (group -> max |theta_hat - centre| / half_width).
    """
    if not family(controller).adaptive or "sets" not in table:
        return []
    done = []
    for group, x in excursion.items():
        if x is None or x < EDGE:
            continue
        if group == "friction":
            keys, index = [k for k in table["sets"] if k[:2] in ("fv", "fc")], 0
        elif group[:1] in ("k", "l") and group[1:].isdigit():
            i = int(group[1:])
            keys = [k for k in table["sets"] if (k[:1] == "d" and k[1:].isdigit()) == (group[0] == "l")
                    and k[:2] not in ("fv", "fc")]
            index = i
        else:
            continue
        for k in keys:
            hw = table["sets"][k]["half_width"]
            if index < len(hw):
                hw[index] *= 2.0
                done.append(f"{k}[{index}]")
    return done
