"""What a scenario states that a design needs: the plant, the loop, the trajectory, the nominal parameters.

A design reads only the parts of a scenario that describe the machine and the task, never its
gains: ``[plant]``, ``[loop]`` (Ts, delay, sensing, torque limits), ``[control]`` (design model,
joints, desired motion) and the nominal parameters ``control.gains.nominal``. From them it
derives the sizes every set and bound is made from (docs/design.md, "What is derived"):

- *the plant is a simulation of the design model* (the design model is the plant's): every size
  is computed from the plant's own signals, over the run: ``spread`` = sup|phi - nominal|,
  ``rate[i]`` = sup|phi^(i)|, ``dist[j]`` = sup|d^(j)|, the friction coefficients;
- *the design model is not the plant's* (a reduced model, as the paper's twin, or a real machine):
  the sizes the plant cannot give are the ranges the user states, by the keys the robust
  controller (22) already uses: ``parameter_error`` (sup|phi_hat - phi|), ``parameter_rate``
  (sup|phi'|), ``disturbance_bound`` (sup|d|), and ``derivative_bound`` (c_p),
  ``disturbance_derivative_bound`` (c_r); a missing one is a one-line error naming it. The
  disturbance's derivatives of other orders follow from one frequency,
  ``omega_d = (c_r / sup|d|)^(1/r)`` (exact for a single sinusoid), stated in the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..._errors import ScenarioError

ORDERS = 4  # derivatives 0..3 of every signal: enough for p, r <= 3


@dataclass
class Knowledge:
    model: object  # the design model
    joints: list  # controlled plant joints
    same_model: bool
    nominal: dict  # parameter -> nominal value
    spread: dict  # parameter -> sup|phi - nominal|
    rate: dict  # parameter -> [sup|phi^(i)|, i = 0..3] (i = 0 unused)
    varying: list  # the time-varying parameters
    dist: list  # per controlled joint: [sup|d^(j)|, j = 0..3]
    friction: list  # per controlled joint: (viscous, coulomb) of the plant
    torque_limit: list | None  # per controlled joint
    Ts: float
    delay: int
    duration: float
    inertia: list  # per controlled joint: 1 / (M^-1)_aa at q_d(0), nominal parameters
    feedforward: list  # per controlled joint: sup |Y1 phi_nominal| along q_d (the nominal model's torque)
    desired: list = field(default_factory=list)  # the desired motion's signals
    inertia_range: list = field(default_factory=list)  # per controlled joint: (least, largest) 1 / (M^-1)_aa the plant may have
    sources: dict = field(default_factory=dict)  # what each size came from (the file's comments)


def _stated(gains: dict, key: str, name: str, what: str):
    table = gains.get(key) or {}
    if name not in table:
        raise ScenarioError(f"control.gains.{key}.{name}: needed ({what}; the design model is not the plant's, so it "
                            f"cannot be computed from the plant's signals)")
    v = table[name]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise ScenarioError(f"control.gains.{key}.{name}: must be a number >= 0, got {v!r}")
    return float(v)


def gather(sc, raw_gains: dict) -> Knowledge:
    """The :class:`Knowledge` of scenario ``sc`` (built without controllers) and its raw ``[control.gains]`` table."""
    from ...scenarios._robot import design_model
    from ...scenarios._signals import SineBank

    plant = sc.plant
    c = sc.control
    model = design_model(sc)
    joints = list(c.joints or range(plant.n))
    if model.n != len(joints):
        raise ScenarioError(f"control.design_model: {model.name!r} has {model.n} joint(s) but control.joints selects {len(joints)}")
    if len(c.desired) != model.n:
        raise ScenarioError(f"control.desired: needs {model.n} signal(s), one per controlled joint, got {len(c.desired)}")
    same = model.name == plant.model.name and len(joints) == plant.n
    names = list(model.parameter_names)
    nominal_in = raw_gains.get("nominal") or {}
    if not isinstance(nominal_in, dict):
        raise ScenarioError("control.gains.nominal: must be a table {parameter = value}")
    nominal = {}
    # a model read from a URDF states its own values (the payload's mass 0): the nominal ones unless the file says
    own = getattr(model, "parameters_of", None) if getattr(model, "chain", None) is not None else None
    urdf_values = dict(zip(names, (float(x) for x in own()), strict=True)) if callable(own) else {}
    for k in names:
        v = nominal_in.get(k, urdf_values.get(k))
        if v is None:
            raise ScenarioError(f"control.gains.nominal.{k}: needed (the nominal value of every parameter of the "
                                f"{model.name} design model: {', '.join(names)})")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ScenarioError(f"control.gains.nominal.{k}: must be a finite number, got {v!r}")
        nominal[k] = float(v)
    for k in nominal_in:
        if k not in names:
            from ...scenarios._schema import _suggest
            raise ScenarioError(f"control.gains.nominal: unknown key {k!r}{_suggest(k, names)}; allowed: {', '.join(names)}")
    H = sc.loop.duration
    sources = {}
    spread, rate, varying = {}, {}, []
    nd = len(joints)
    if same:
        t = np.linspace(0.0, H, 20001)
        vals = plant.phi.values(t, 0)
        bounds = [np.asarray(plant.phi.derivative_bound(i, H), float) for i in range(1, ORDERS)]
        for j, k in enumerate(names):
            spread[k] = float(np.max(np.abs(vals[:, j] - nominal[k])))
            rate[k] = [0.0] + [float(b[j]) for b in bounds]
            if rate[k][1] > 1e-12 * max(1.0, abs(nominal[k])):
                varying.append(k)
        dbank = SineBank([plant.dist.signals[j] for j in joints]) if plant.dist.signals else None
        dist = [[0.0] * ORDERS for _ in range(nd)]
        if dbank is not None:
            for i in range(ORDERS):
                b = dbank.derivative_bound(i, H)
                for a in range(nd):
                    dist[a][i] = float(b[a])
        sources["sizes"] = "computed from the plant's signals over the run (the design model is the plant's)"
    else:
        order_in = raw_gains.get("order") or {}
        c_p = raw_gains.get("derivative_bound") or {}
        for k in names:
            spread[k] = _stated(raw_gains, "parameter_error", k, "sup|phi_hat - phi| of the nominal value")
            moving = (k in order_in and order_in[k] > 1) or (k in c_p and c_p[k] > 0) or \
                     float((raw_gains.get("parameter_rate") or {}).get(k, 0.0) or 0.0) > 0
            r1 = _stated(raw_gains, "parameter_rate", k, "sup|phi'|") if moving else 0.0
            r2 = _stated(raw_gains, "derivative_bound", k, "c_p = sup|phi''| of a time-varying parameter") if moving else 0.0
            rate[k] = [0.0, r1, r2, r2 * (r2 / r1) if r1 > 0 else 0.0]  # phi''' from one frequency omega = phi''/phi'
            if moving:
                varying.append(k)
        D = raw_gains.get("disturbance_bound")
        if not isinstance(D, (list, tuple)) or len(D) != nd:
            raise ScenarioError(f"control.gains.disturbance_bound: needed, {nd} value(s) >= 0 (sup|d| per controlled joint; "
                                f"the design model is not the plant's)")
        cr = raw_gains.get("disturbance_derivative_bound")
        r_in = int(raw_gains.get("disturbance_order", 3) or 3)
        if not isinstance(cr, (list, tuple)) or len(cr) != nd:
            raise ScenarioError(f"control.gains.disturbance_derivative_bound: needed, {nd} value(s) >= 0 (c_r = sup|d^(r)| "
                                f"per controlled joint, r = disturbance_order = {r_in}; the design model is not the plant's)")
        dist = []
        for a in range(nd):
            d0, cra = float(D[a]), float(cr[a])
            w = (cra / d0) ** (1.0 / r_in) if d0 > 0 and cra > 0 else 0.0
            dist.append([d0 * w ** i for i in range(ORDERS)])
        sources["sizes"] = (f"stated: parameter_error, parameter_rate, derivative_bound, disturbance_bound, "
                            f"disturbance_derivative_bound (r = {r_in}); the disturbance's other derivatives from one "
                            f"frequency omega_d = (c_r / sup|d|)^(1/r) = " + ", ".join(
                                f"{(float(cr[a]) / float(D[a])) ** (1.0 / r_in):.4g}" if float(D[a]) > 0 else "0" for a in range(nd)) + " rad/s")
    fr = [(float(plant.friction[j]), float(plant.friction[plant.n + j])) for j in joints]
    lim = [float(sc.loop.torque_limit[j]) for j in joints] if sc.loop.torque_limit else None
    from ...scenarios._for_model import gains_by_rule
    g = gains_by_rule(model, list(c.desired), nominal, 1.0, sc.loop.Ts, H, sc.loop.Ts)
    bank = SineBank(list(c.desired))
    t = np.linspace(0.0, H, 2001)
    Q, DQ, DDQ = bank.values(t, 0), bank.values(t, 1), bank.values(t, 2)
    phin = np.array([nominal[k] for k in names])
    ff = np.array([model.regressor(Q[i], DQ[i], DQ[i], DDQ[i]) @ phin for i in range(len(t))])
    inertia_range = _inertia_range(model, plant, same, nominal, spread, Q, H)
    return Knowledge(inertia_range=inertia_range,
                     model=model, joints=joints, same_model=same, nominal=nominal, spread=spread, rate=rate, varying=varying,
                     dist=dist, friction=fr, torque_limit=lim, Ts=float(sc.loop.Ts), delay=int(sc.loop.delay), duration=H,
                     inertia=[float(x) for x in g["inertia"]], feedforward=[float(x) for x in np.abs(ff).max(axis=0)], desired=list(c.desired),
                     sources=sources)


def _inertia_range(model, plant, same: bool, nominal: dict, spread: dict, Q, H: float) -> list:
    """Per controlled joint, the least and largest ``1 / (M^-1)_aa`` along q_d: over the plant's phi(t) (the design
    model is the plant's), else at the nominal parameters moved by their stated spread (both ways, each at least 10%)."""
    names = list(model.parameter_names)
    if same:
        ts = np.linspace(0.0, H, 201)
        phis = plant.phi.values(ts, 0)
        pairs = [(Q[min(int(i * (len(Q) - 1) / (len(ts) - 1)), len(Q) - 1)], phis[i]) for i in range(len(ts))]
    else:
        nom = np.array([nominal[k] for k in names])
        sp = np.array([max(spread[k], 0.1 * abs(nominal[k])) for k in names])
        pairs = [(q, nom + s * sp) for q in Q[:: max(1, len(Q) // 50)] for s in (-1.0, 1.0)]
    vals = []
    for q, phi in pairs:
        M = model.mass_matrix(q, phi)
        try:
            vals.append(1.0 / np.diag(np.linalg.inv(M)))
        except np.linalg.LinAlgError:
            continue
    v = np.array(vals)
    return [(float(v[:, a].min()), float(v[:, a].max())) for a in range(model.n)]
