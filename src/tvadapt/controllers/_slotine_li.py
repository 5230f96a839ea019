"""The Slotine–Li family: ``slotine-li`` (p_j = 1, no disturbance estimate), ``slotine-li-bias`` (plus a constant
disturbance estimate, r = 1) and the ablation ``slotine-li-bias-rate`` (plus a constant-velocity disturbance model,
r = 2, re-expanded at every sample: docs/method.md (B1)-(B5)); no robust term, no intervals."""

from __future__ import annotations

from ._family import Family


def _rate_gains_from_taylor(shared: dict, override: dict) -> dict:
    """The shared table as slotine-li-bias-rate reads it: a disturbance gain list ``dX = [G0, G1, ...]``
    of ``[control.gains]`` is taylor-adaptive's (``dl1/dt = G1 tau s``, tau = t - t0), so where the controller's own
    table gives no ``gamma.dX`` its rate gain is the equivalent ``gamma_1 = G1 T / 2`` (docs/method.md
    (B5); T the shared interval, the mean of tau over an interval being T / 2). A gain of the
    controller's own table is its own (``dl1/dt = gamma_1 s``) and is taken as it is."""
    own = (override.get("gamma") or {}) if isinstance(override.get("gamma"), dict) else {}
    gamma = shared.get("gamma") or {}
    T = shared.get("interval")
    if not isinstance(gamma, dict) or not isinstance(T, (int, float)):
        return shared
    conv = {}
    for key, vals in gamma.items():
        if key[:1] == "d" and key[1:].isdigit() and key not in own and isinstance(vals, (list, tuple)) and len(vals) >= 2:
            conv[key] = [vals[0], vals[1] * T / 2.0]
    return {**shared, "gamma": {**gamma, **conv}} if conv else shared


SLOTINE_LI = Family("slotine-li", "Slotine-Li adaptive control", adaptive=True, colour="#2ca02c")  # green
SLOTINE_LI_BIAS = Family("slotine-li-bias", "Slotine-Li with a constant disturbance estimate", adaptive=True,
                         disturbance_order=1, colour="#9467bd")  # purple
# its rate gain gamma.dX[1] means dl1/dt = gamma_1 s, not taylor-adaptive's gamma_1 tau s: an older scenario's shared
# table does not carry it (needs_own_gains)
SLOTINE_LI_BIAS_RATE = Family("slotine-li-bias-rate", "Slotine-Li with a constant-velocity disturbance model, re-expanded "
                              "at every sample", adaptive=True, disturbance_order=2, rate_state=True, reexpand=True,
                              shared_gains=_rate_gains_from_taylor, needs_own_gains=True)
FAMILIES = (SLOTINE_LI, SLOTINE_LI_BIAS, SLOTINE_LI_BIAS_RATE)
