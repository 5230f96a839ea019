"""A runnable scenario for any model, with gains by one stated rule (the filling arm's).

For the desired motion q_d(t) and the nominal parameters, with w0 the one tuning number:

* ``I_a = 1 / (M^-1)_aa`` at q_d(0) with the nominal parameters (``inertia_at`` overrides some,
  e.g. an empty container): the smallest inertia joint a sees (the other joints free);
* ``Kv_a = 2 I_a w0`` and ``Lambda_a = w0 / 4``: linearised about the truth, joint a's s-loop
  ``I_a s'' + Kv_a s' + sum_j Gamma_j Y_aj^2 s = 0`` has both poles at -w0 when
  ``sum_j Gamma_j Y_aj^2 = I_a w0^2``, shared equally by the m_a estimates acting on joint a:
  ``Gamma_j = min_a I_a w0^2 / (m_a Y_aj^2)``, Y_aj the RMS of Y1's column along q_d;
* or, for the parameters given a set half-width ``sigma_j`` (``half_width``), the same share of joint a's
  ``I_a w0^2`` (``n_a / m_a`` of it, n_a of them acting on joint a) split in proportion to ``sigma_j^2 Y_aj^2``
  instead of equally: ``Gamma_j = g0 sigma_j^2``, ``g0 = min_a (n_a / m_a) I_a w0^2 / sum_j sigma_j^2 Y_aj^2``.
  The sets act as the estimates' prior spread (Gamma as a prior covariance): an estimate moves, in units of its
  set, by ``g0 sigma_j Y_aj s``, as much as the parameter can change the torque over its set, where the equal
  share gives a weakly excited parameter with a small set a gain that throws it across its set at every sample;
* higher Taylor coefficients adapt at the same speed as the value: ``Gamma_ki = Gamma_k0 (2i + 1) / T^(2i)``
  (the RMS of (t - t0)^i over an interval is T^i / sqrt(2i + 1));
* friction (when the plant has some) and the constant disturbance estimate of slotine-li-bias:
  ``Gamma_fv = I_a w0^2 / (m_a rms(dq_d)^2)``, ``Gamma_fc = Gamma_d = I_a w0^2 / m_a``.

Sets: centred on the nominal values with half-width ``set_width * |nominal|``; a rate
coefficient's set is centred on 0 with half-width ``rate_width``. Keep ``w0 Ts <= 0.2``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._errors import ScenarioError


def gains_by_rule(model, desired, nominal, w0: float, Ts: float, duration: float, interval: float,
                  order: dict | None = None, inertia_at: dict | None = None, half_width: dict | None = None) -> dict:
    """Kv, Lambda and the gains Gamma of every estimate, by the rule of the module docstring (``half_width``:
    ``{parameter: sigma}`` for the parameters whose gains follow their sets)."""
    from ._signals import SineBank
    bank = desired if isinstance(desired, SineBank) else SineBank(desired)
    names = model.parameter_names
    nom0 = np.array([float({**nominal, **(inertia_at or {})}[k]) for k in names])
    t = np.arange(0.0, duration, Ts)
    Q, DQ, DDQ = bank.values(t, 0), bank.values(t, 1), bank.values(t, 2)
    M0 = model.mass_matrix(Q[0], nom0)
    if np.linalg.eigvalsh(0.5 * (M0 + M0.T)).min() <= 0:
        raise ScenarioError("gains_by_rule: the nominal mass matrix at q_d(0) is not positive definite")
    inertia = 1.0 / np.diag(np.linalg.inv(M0))
    step = max(1, t.size // 3000)
    Y = np.array([model.regressor(Q[k], DQ[k], DQ[k], DDQ[k]) for k in range(0, t.size, step)])
    rms = np.sqrt((Y**2).mean(axis=0))
    active = rms > 1e-12 * max(1.0, rms.max())
    ma = active.sum(axis=1) + 2
    gamma = {}
    widths = half_width or {}
    sized = [j for j, k in enumerate(names) if k in widths]
    if sized:
        sg = np.array([float(widths[names[j]]) for j in sized])
        if not np.all(np.isfinite(sg) & (sg > 0)):
            raise ScenarioError("gains_by_rule: every half_width must be a finite number > 0")
        load = (sg[None, :] ** 2 * rms[:, sized] ** 2).sum(axis=1)  # sum_j sigma_j^2 Y_aj^2, per joint
        na = active[:, sized].sum(axis=1)
        g_set = min(na[a] / ma[a] * inertia[a] * w0**2 / load[a] for a in range(model.n) if na[a] > 0)
    for j, k in enumerate(names):
        if not active[:, j].any():
            raise ScenarioError(f"gains_by_rule: parameter {k} has no effect along the desired motion (its Y1 column is zero)")
        if j in sized:
            g0 = g_set * float(widths[k]) ** 2
        else:
            g0 = min(inertia[a] * w0**2 / (ma[a] * rms[a, j] ** 2) for a in range(model.n) if active[a, j])
        p = int((order or {}).get(k, 1))
        gamma[k] = [g0 * (2 * i + 1) / interval ** (2 * i) for i in range(p)]
    dqrms = np.sqrt((DQ**2).mean(axis=0))
    for a in range(model.n):
        gamma[f"fv{a + 1}"] = [inertia[a] * w0**2 / (ma[a] * max(dqrms[a], 1e-3) ** 2)]
        gamma[f"fc{a + 1}"] = [inertia[a] * w0**2 / ma[a]]
        gamma[f"d{a + 1}"] = [inertia[a] * w0**2 / ma[a]]
    return {"Kv": list(2.0 * inertia * w0), "Lambda": [w0 / 4.0] * model.n, "gamma": gamma, "inertia": list(inertia)}


def scenario_for(model_name: str, parameters: dict, desired: list, nominal: dict, w0: float = 50.0, Ts: float = 0.002,
                 duration: float = 10.0, interval: float = 0.1, order: dict | None = None, controller: str = "taylor-adaptive",
                 set_width: float = 1.0, rate_width: float = 10.0, disturbance_set: float = 100.0, **plant):
    """A validated :class:`~tvadapt.scenarios.Scenario` for a registered model, gains by :func:`gains_by_rule`.

    ``parameters``: the plant's true phi (numbers or Signal tables, as in ``[plant] parameters``);
    ``desired``: one Signal table per joint; ``nominal``: the controllers' parameter values;
    ``order``: Taylor order p per parameter (the others 1). Further keyword arguments go to
    ``[plant]`` (``viscous``, ``coulomb``, ``q0``, ``dq0``, ``physical``); with friction the
    adaptive controllers estimate it.
    """
    from ..models import get_model
    from ._scenario import Scenario
    from ._schema import Signal, from_dict
    from ._validate import validate
    model = get_model(model_name)
    if w0 * Ts > 0.2:
        raise ScenarioError(f"scenario_for: w0 Ts = {w0 * Ts:.3g} > 0.2: the sampled loop would be too fast for Ts")
    sig = [from_dict(Signal, d, f"desired[{a}]") if isinstance(d, dict) else Signal(offset=float(d)) for a, d in enumerate(desired)]
    order = dict(order or {})
    g = gains_by_rule(model, sig, nominal, w0, Ts, duration, interval, order)
    friction = bool(plant.get("viscous") or plant.get("coulomb"))
    sets = {k: {"centre": [float(nominal[k])] + [0.0] * (order.get(k, 1) - 1),
                "half_width": [set_width * max(abs(float(nominal[k])), 1e-9)] + [rate_width] * (order.get(k, 1) - 1)}
            for k in model.parameter_names}
    gamma = {k: v for k, v in g["gamma"].items() if k in model.parameter_names or k.startswith("d") or friction}
    for a in range(model.n):
        sets[f"d{a + 1}"] = {"centre": [0.0], "half_width": [disturbance_set]}
        if friction:
            fv = (plant.get("viscous") or [0.0] * model.n)[a]
            fc = (plant.get("coulomb") or [0.0] * model.n)[a]
            sets[f"fv{a + 1}"] = {"centre": [0.0], "half_width": [4.0 * fv + 1e-3]}
            sets[f"fc{a + 1}"] = {"centre": [0.0], "half_width": [4.0 * fc + 1e-3]}
    from ._signals import SineBank
    start = SineBank(sig)  # the plant starts on the desired motion unless told otherwise
    q0 = plant.pop("q0", [float(v) for v in start.value(0.0)])
    plant.setdefault("dq0", [float(v) for v in start.derivative(0.0, 1)])
    data: dict[str, Any] = {
        "name": f"{model_name}-closed-loop", "controller": controller,
        "plant": {"model": model_name, "parameters": parameters, "q0": q0, **plant},
        "loop": {"duration": duration, "Ts": Ts, "substep": Ts / 4, "settle_time": min(1.0, duration / 2)},
        "control": {"desired": desired, "gains": {
            "Kv": g["Kv"], "Lambda": g["Lambda"], "interval": interval, "order": order, "disturbance_order": 0,
            "friction": "estimate" if friction else "none", "nominal": dict(nominal), "gamma": gamma, "sets": sets}},
    }
    if "physical" in plant:
        data["plant"].pop("parameters")
    sc = from_dict(Scenario, data, "scenario_for")
    validate(sc, "scenario_for")
    return sc
