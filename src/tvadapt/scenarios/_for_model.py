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

import re
from typing import Any

import numpy as np

from .._errors import ScenarioError
from ._scenario import DEFAULT_CONTROLLER


def gains_by_rule(model, desired, nominal, w0: float, Ts: float, duration: float, interval: float,
                  order: dict | None = None, inertia_at: dict | None = None, half_width: dict | None = None) -> dict:
    """Kv, Lambda and the gains Gamma of every estimate, by the rule of docs/models.md (``half_width``:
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
            raise ScenarioError(f"gains_by_rule: parameter {k} has no effect along the desired motion (its Y1 column is "
                                f"zero there); {what_excites(model, j, Q[0])}")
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


def what_excites(model, j: int, q0) -> str:
    """What motion would make parameter ``j`` of ``model`` act: the joints whose motion alone (from postures about
    ``q0``) gives its Y1 column a value, else the pairs of joints moving together, or a change of posture (gravity)."""
    rng = np.random.default_rng(0)
    n = model.n
    names = [f"q{a + 1}" for a in range(n)]
    joint_names = getattr(model, "joint_names", None)
    if joint_names:
        names = [f"q{a + 1} ({joint_names[a]})" for a in range(n)]

    def acts(moving, static=False) -> bool:
        for _ in range(8):
            q = np.asarray(q0, float) + rng.uniform(-1.0, 1.0, n)
            dq, ddq = np.zeros(n), np.zeros(n)
            if not static:
                dq[moving] = rng.normal(size=len(moving))
                ddq[moving] = rng.normal(size=len(moving))
            col = model.regressor(q, dq, dq, ddq)[:, j]
            if np.max(np.abs(col)) > 1e-9 * max(1.0, float(np.max(np.abs(model.regressor(q, dq, dq, ddq))))):
                return True
        return False

    single = [names[b] for b in range(n) if acts([b])]
    if single:
        return f"a motion of {', '.join(single)} would excite it (each of them moving is enough; their changes must not cancel)"
    pairs = [f"{names[a]} with {names[b]}" for a in range(n) for b in range(a + 1, n) if acts([a, b])]
    if pairs:
        return f"moving {'; or '.join(pairs[:4])} at the same time would excite it"
    if acts([], static=True):
        return "it acts through gravity only: other postures excite it (move the joints further from their start)"
    return "no motion of the joints excites it about these postures: it does not act on this chain"


def scenario_for(model_name: str | None, parameters: dict | None, desired: list, nominal: dict | None = None, w0: float = 50.0,
                 Ts: float = 0.002, duration: float = 10.0, interval: float = 0.1, order: dict | None = None,
                 controller: str = DEFAULT_CONTROLLER, set_width: float = 1.0, rate_width: float = 10.0,
                 disturbance_set: float = 100.0, zero_width: float = 1e-2, torque_limit: list | None = None, **plant):
    """A validated :class:`~tvadapt.scenarios.Scenario` for a registered model or a URDF robot, gains by
    :func:`~tvadapt.scenarios.gains_by_rule`.

    ``model_name``: a registered model, or None with ``urdf=PATH`` (and ``locked``, ``payload``, ``gravity``, as in
    ``[plant]``) among the keyword arguments; ``parameters``: the plant's true phi (numbers or Signal tables, as in
    ``[plant] parameters``), None when ``physical`` gives it (a URDF robot with a payload: ``physical={"m_p": ...}``,
    the payload's mass); ``desired``: one Signal table per joint; ``nominal``: the controllers' parameter values
    (default: the model's own, a URDF's values with the payload's mass 0); ``order``: Taylor order p per parameter
    (the others 1); ``torque_limit``: per joint (default: the model's, a URDF's ``<limit effort>``, where finite).
    Further keyword arguments go to ``[plant]`` (``viscous``, ``coulomb``, ``q0``, ``dq0``, ``physical``, the URDF
    keys); with friction the adaptive controllers estimate it.

    Sets: centred on the nominal values, half-width ``set_width * |nominal|``; for a nominal of 0 (a payload's mass)
    the range the plant states instead, ``1.5 sup|phi_j(t) - 0|`` over the run (the true value inside the set's inner
    part with a margin), or ``zero_width`` when the plant's value is 0 too.
    """
    from ._plant import Plant as SimulatedPlant
    from ._robot import plant_model
    from ._scenario import Scenario
    from ._schema import Plant, Signal, from_dict
    from ._validate import validate
    if w0 * Ts > 0.2:
        raise ScenarioError(f"scenario_for: w0 Ts = {w0 * Ts:.3g} > 0.2: the sampled loop would be too fast for Ts")
    plant_table: dict[str, Any] = {**({"model": model_name} if model_name else {}), **plant}
    if parameters is not None and "physical" not in plant:  # phi follows from the physical quantities when given
        plant_table["parameters"] = parameters
    if not model_name and not plant.get("urdf"):
        raise ScenarioError("scenario_for: a model name, or urdf= the path of a URDF file")
    model = plant_model(from_dict(Plant, {k: v for k, v in plant_table.items() if k in ("model", "urdf", *URDF_TABLE)},
                                  "scenario_for.plant"))
    if nominal is None:
        if not callable(getattr(model, "parameters_of", None)):
            raise ScenarioError(f"scenario_for: nominal: needed (the {model.name} model states no values of its own)")
        nominal = dict(zip(model.parameter_names, (float(x) for x in model.parameters_of()), strict=True))  # type: ignore[attr-defined]  # checked above
    sig = [from_dict(Signal, d, f"desired[{a}]") if isinstance(d, dict) else Signal(offset=float(d)) for a, d in enumerate(desired)]
    order = dict(order or {})
    g = gains_by_rule(model, sig, nominal, w0, Ts, duration, interval, order)
    friction = bool(plant.get("viscous") or plant.get("coulomb"))
    from ._signals import SineBank
    start = SineBank(sig)  # the plant starts on the desired motion unless told otherwise
    plant_table.setdefault("q0", [float(v) for v in start.value(0.0)])
    plant_table.setdefault("dq0", [float(v) for v in start.derivative(0.0, 1)])
    true_plant = SimulatedPlant.from_spec(from_dict(Plant, plant_table, "scenario_for.plant"))

    def half_width(k: str) -> float:
        nom = float(nominal[k])
        if nom != 0.0:
            return set_width * abs(nom)
        spread = float(true_plant.phi.derivative_bound(0, duration)[model.parameter_names.index(k)])  # sup |phi_j(t)|
        return 1.5 * spread if spread > 0 else zero_width

    sets = {k: {"centre": [float(nominal[k])] + [0.0] * (order.get(k, 1) - 1),
                "half_width": [half_width(k)] + [rate_width] * (order.get(k, 1) - 1)}
            for k in model.parameter_names}
    gamma = {k: v for k, v in g["gamma"].items() if k in model.parameter_names or k.startswith("d") or friction}
    for a in range(model.n):
        sets[f"d{a + 1}"] = {"centre": [0.0], "half_width": [disturbance_set]}
        if friction:
            fv = (plant.get("viscous") or [0.0] * model.n)[a]
            fc = (plant.get("coulomb") or [0.0] * model.n)[a]
            sets[f"fv{a + 1}"] = {"centre": [0.0], "half_width": [4.0 * fv + 1e-3]}
            sets[f"fc{a + 1}"] = {"centre": [0.0], "half_width": [4.0 * fc + 1e-3]}
    loop: dict[str, Any] = {"duration": duration, "Ts": Ts, "substep": Ts / 4, "settle_time": min(1.0, duration / 2)}
    limit = list(torque_limit) if torque_limit is not None else [float(x) for x in getattr(model, "torque_limit", ())]
    if limit and all(np.isfinite(limit)) and all(x > 0 for x in limit):
        loop["torque_limit"] = limit
    label = model_name or re.sub(r"[^A-Za-z0-9_.-]+", "-", str(getattr(getattr(model, "chain", None), "robot", "robot")))
    data: dict[str, Any] = {
        "name": f"{label}-closed-loop", "controller": controller,
        "plant": plant_table,
        "loop": loop,
        "control": {"desired": desired, "gains": {
            "Kv": g["Kv"], "Lambda": g["Lambda"], "interval": interval, "order": order, "disturbance_order": 0,
            "friction": "estimate" if friction else "none", "nominal": dict(nominal), "gamma": gamma, "sets": sets}},
    }
    sc = from_dict(Scenario, data, "scenario_for")
    validate(sc, "scenario_for")
    return sc


URDF_TABLE = ("locked", "payload", "gravity")
