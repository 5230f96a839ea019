"""The initial design of every controller: the gains rule's poles, with the sampling and the delay checked.

**Disturbance loop (poles at -w0).** :func:`tvadapt.experiments.study._gains.disturbance_gains` places the
averaged s-loop ``I s^(r+1) + Kv s^r + ...`` at ``I (s + w0)^(r+1)`` for the chosen T and r
(docs/recommendation.md). The controllers differ only in r: taylor-adaptive the chosen r,
slotine-li-bias r = 1 (one integrator), slotine-li-bias-rate r = 2 in its own form
(``G0 = 3 I w0^2``, ``G1 = I w0^3``, (B1)-(B5) of docs/method.md), slotine-li, pd-ff and robust
r = 0 (``Kv = I w0``).

**w0 from the sampling and the delay.** The rule is the Ts -> 0 limit without delay; the design
takes the largest w0 on a grid (ratio 2^(1/4), from ``W0_TS_MAX / Ts`` down) whose *exact sampled
loop with the delay* (:mod:`._loop`) decays at least at ``DECAY_NOMINAL`` w0 and that stays stable
with ``DECAY_MARGIN`` w0 with **one more sample of delay** (the design's margin run).

The sensing's lag counts as delay in that check (:func:`sensing_delay`: a differenced velocity
lags by half a sample, rounded up to one; on the twin, without it the rule's w0 = 50 rad/s with
one sample of computation delay failed its margin run).

**Lambda** = ``LAMBDA_RATIO`` w0 (below the loop, as the built-in scenarios' 20-50 rad/s at
w0 = 80-100). **Parameter and friction gains** by :func:`tvadapt.scenarios._for_model.gains_by_rule`
(each estimate's share of ``I_a w_p^2``) with ``w_p = w0 / PARAMETER_DECADE`` when a disturbance
estimate is placed at w0 (a decade below, so the parameter estimators do not move the placed
poles: on the twin this gives the scenario's Gamma_I ~ 5) and ``w_p = w0`` without one; a higher
coefficient by the study's equal adaptation rate (:func:`tvadapt.experiments.study._gains.parameter_gains`).
The tuner then refines all of them (:mod:`._refine`).
"""

from __future__ import annotations

import math

from ...controllers._registry import family
from ..study._gains import disturbance_gains, parameter_gains, regressor_moments
from ._loop import decay_rate

W0_TS_MAX = 0.2  # w0 Ts at most (docs/recommendation.md, step 1)
DECAY_NOMINAL = 0.25  # the sampled loop with the stated delay decays at least at this fraction of w0
DECAY_MARGIN = 0.1  # ... and with one more sample of delay at this fraction
LAMBDA_RATIO = 0.5
PARAMETER_DECADE = 10.0
GRID = 2 ** 0.25
W0_MIN_TS = 0.005  # the grid's floor, w0 Ts

BOUNDARY_LAYER = {"taylor": 0.0, "worst-case": 1e-3}  # rad/s: the rule's boundary layer, by the family's robust term


def disturbance_order(controller, choice) -> int:
    """r of ``controller`` (a name or a Family): the recommendation's with the Taylor orders, else its family's own."""
    return family(controller).design_disturbance_order(choice.r)


def loop_gains(inertia: float, w0: float, r: int, N: int, Ts: float, controller) -> tuple[float, list[float]]:
    """(Kv, the disturbance gains as the controller's own table takes them) placing the poles at -w0."""
    if family(controller).rate_state:  # its own form: dl0/dt = G0 s + l1, dl1/dt = G1 s (B1)
        return 3.0 * inertia * w0, [3.0 * inertia * w0 ** 2, inertia * w0 ** 3]
    return disturbance_gains(inertia, w0, r, N, Ts)


def _loop_for_check(inertia, w0, r, N, Ts, controller):
    """(Kv, gains in the paper's form) of the sampled-loop check (the bias-rate form is the paper's r = 2 at T = Ts, (B5))."""
    if family(controller).rate_state:
        return disturbance_gains(inertia, w0, 2, 1, Ts)
    return disturbance_gains(inertia, w0, r, N, Ts)


def sensing_delay(loop) -> int:
    """Whole samples the sensing adds to the loop's delay: a backward-differenced velocity lags by half a sample and a
    first-order filter by its time constant 1 / (2 pi f_c); rounded up (the check is conservative)."""
    if loop.velocity != "difference":
        return 0
    lag = 0.5 + (1.0 / (2 * math.pi * loop.velocity_cutoff * loop.Ts) if loop.velocity_cutoff > 0 else 0.0)
    return int(math.ceil(lag - 1e-9))


def rule_w0(inertias, r: int, N: int, Ts: float, delay: int, controller, ranges=None) -> tuple[float, list[dict]]:
    """The largest w0 on the grid that passes the sampled-loop checks for every controlled joint; and the checks made.

    ``ranges``: per joint, the (least, largest) inertia the plant may have: the loop designed for the
    nominal inertia is checked on the least and the largest (a lighter joint makes the loop faster,
    the delay's phase lag larger)."""
    w0 = W0_TS_MAX / Ts
    checks = []
    while w0 * Ts >= W0_MIN_TS:
        ok = True
        for a_, I in enumerate(inertias):
            kv, gl = _loop_for_check(I, w0, r, N, Ts, controller)
            for Ia in (ranges[a_] if ranges else (I,)):
                a, b = decay_rate(Ia, kv, gl, N, Ts, delay), decay_rate(Ia, kv, gl, N, Ts, delay + 1)
                checks.append({"w0": w0, "inertia": Ia, "decay": a, "decay_one_more_delay": b})
                ok = ok and a >= DECAY_NOMINAL * w0 and b >= DECAY_MARGIN * w0
        if ok:
            return w0, checks
        w0 /= GRID
    return w0 * GRID, checks


def parameter_and_friction_gains(know, choice, w0: float, r: int) -> dict:
    """gamma of every parameter coefficient and friction estimate (module docstring)."""
    from ...scenarios._for_model import gains_by_rule
    wp = w0 / PARAMETER_DECADE if r > 0 else w0
    order = {k: (choice.order.get(k, 1)) for k in know.model.parameter_names}
    g = gains_by_rule(know.model, list(know.desired), know.nominal, wp, know.Ts, know.duration, choice.N * know.Ts)
    out = {}
    moments: dict[str, tuple[float, float, float]] | None = None
    for k in know.model.parameter_names:
        p = order[k]
        if p == 1:
            out[k] = [float(g["gamma"][k][0])]
        else:
            if moments is None:
                from ...scenarios._signals import SineBank
                moments = regressor_moments(know.model, SineBank(list(know.desired)), know.duration)
            out[k] = parameter_gains(float(g["gamma"][k][0]), *moments[k], p, choice.N * know.Ts)
    for a in range(know.model.n):
        out[f"fv{a + 1}"] = [float(g["gamma"][f"fv{a + 1}"][0])]
        out[f"fc{a + 1}"] = [float(g["gamma"][f"fc{a + 1}"][0])]
    return out


def initial_table(controller, know, choice, w0: float, lam_ratio: float = LAMBDA_RATIO) -> dict:
    """The [controllers.NAME] gains of ``controller`` (a name or a Family) at ``w0`` (its sets, bounds and the rest come
    from :mod:`._sets`): what its Family's choices need (the gains of what adapts, the interval and boundary rule, the
    orders, the robust term's boundary layer)."""
    fam = family(controller)
    r = fam.design_disturbance_order(choice.r)
    n = know.model.n
    table: dict = {"Lambda": [lam_ratio * w0] * n, "lookahead": 0}
    if know.delay > 0:  # predict over the stated delay with the commands in flight (docs/method.md (L4)): on the delayed
        # twin the rule's scan reached 8.7e-4 rad so, against 1.4e-3 with (L1) and 2.5e-3 without lookahead (docs/design.md)
        table["lookahead"] = int(know.delay)
        table["prediction"] = "model"
    kvs, dg = [], {}
    for a in range(n):
        kv, gl = loop_gains(know.inertia[a], w0, r, choice.N, know.Ts, controller)
        kvs.append(float(kv))
        if r:
            dg[f"d{a + 1}"] = [float(x) for x in gl]
    table["Kv"] = kvs
    if fam.adaptive:
        gam = parameter_and_friction_gains(know, choice, w0, r)
        gam.update(dg)
        table["gamma"] = gam
    if fam.intervals:
        table["interval"] = choice.N * know.Ts
    if fam.taylor_orders:
        table.update({"order": dict(choice.order), "disturbance_order": r})
    if fam.intervals:
        table["reset"] = choice.reset
    if fam.has_robust_term:
        table["boundary_layer"] = BOUNDARY_LAYER[fam.robust]
    return table
