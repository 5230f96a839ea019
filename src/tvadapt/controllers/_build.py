"""Scenario -> Design: every named controller is law (10) with its own data, chosen by its :class:`~.family.Family`
(:mod:`._registry`); :class:`~.design.Design` is that data, frozen."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import MissingGainError, ScenarioError
from ..engine._pack import MAX_SENT, Reset
from ..equations._projection import projection_function
from ..equations._taylor import residue_bound, residue_rate_bound
from ..scenarios._motion import MotionBank
from ..scenarios._plant import Plant
from ..scenarios._robot import design_model
from ..scenarios._scenario import Scenario
from ..scenarios._schema import Gains, GainsOverride, from_dict, merge, to_dict
from ..scenarios._signals import SineBank
from ._design import Design
from ._family import Family
from ._registry import family

MAX_INTERVAL = 50_000_000  # samples in an interval T: the longest run's (scenarios.validate.MAX_SAMPLES)
WIDE = 1e12  # half-width of the "set" of an entry that never adapts (never active)


def effective_gains(scenario: Scenario, name: str | Family) -> Gains:
    """``[control.gains]`` with ``[controllers.NAME]`` merged on top, validated (``name`` a registered name or a
    :class:`~tvadapt.controllers.Family`)."""
    fam = family(name)
    name = fam.name
    own = scenario.controllers.get(name)
    override = own.table() if own is not None else {}
    if not override and fam.shared_gains is None and isinstance(scenario.control.gains, Gains):
        return scenario.control.gains  # validated when the scenario was read (a round trip gives the same Gains)
    shared = to_dict(scenario.control.gains)
    if fam.shared_gains is not None:
        shared = fam.shared_gains(shared, override)
    raw = merge(shared, override)
    return from_dict(Gains, raw, f"controllers.{name}")


def control_period(scenario: Scenario) -> float:
    """The controller's period: Ts, or the RK4 substep in continuous mode."""
    return scenario.loop.substep if scenario.loop.mode == "continuous" else scenario.loop.Ts


def build_design(scenario: Scenario, name: str | Family | None = None, plant: Plant | None = None) -> Design:
    """The frozen data of controller ``name`` (a registered name or a :class:`~tvadapt.controllers.Family`; default:
    the scenario's) on the scenario's plant (or ``plant``, the same plant already built): the controlled joints, the
    gains with ``[controllers.NAME]`` merged on, every estimated coefficient with its gain, set and initial value, the
    interval and the residue bounds (5), (7), (9) or (22). Any bad value is a one-line ScenarioError naming the key it
    came from. The steps: the controlled joints, the estimates (θ's entries in order), their projection groups, the
    interval, the law's options, the residue bounds."""
    fam = family(name or scenario.controller)
    name = fam.name
    g = effective_gains(scenario, fam)
    overrides = scenario.controllers.get(name) or GainsOverride()

    def wk(key: str) -> str:
        """Where a gains key came from: the controller's override table or the shared one."""
        return f"controllers.{name}.{key}" if key in overrides else f"control.gains.{key}"

    plant = plant or Plant.from_spec(scenario.plant_spec)
    model = design_model(scenario)
    joints, open_loop, same_model = _controlled_joints(scenario, plant, model)
    n = joints.shape[0]
    Kv = _per_joint(g.Kv, n, wk('Kv'))
    lam = _per_joint(g.Lambda, n, wk('Lambda'))
    Ts = control_period(scenario)
    _check_coefficient_tables(scenario, name, g, model, n)
    est = _estimates(fam, g, model, plant, joints, wk)
    eps, q_exp = _projection_groups(g, est, wk)
    interval_samples, T, reset = _interval(fam, g, Ts, wk)
    robust_mode = _law_options(fam, g, wk)
    # with lookahead = k the polynomials are evaluated up to tau_local = T - Ts + k Ts and that torque acts for one more
    # sample: the residues must be bounded over [0, T + k Ts], not [0, T] (docs/method.md (L2))
    T_residue = T + int(g.lookahead) * Ts
    dphi, ddphi, dd, c_phi, c_d = _residue_bounds(fam, g, robust_mode, scenario, plant, model, joints, same_model, est,
                                                  T_residue, wk)
    return Design(
        name=name, model=model, joints=joints, open_loop=open_loop, desired=desired_bank(scenario, n, Ts, int(g.lookahead)),
        Kv=Kv, lam=lam, Ts=Ts, interval_samples=interval_samples, reset=reset,
        coef_param=est.coef_param, coef_order=est.coef_order,
        fric_col=est.fric_col, friction_sign=g.friction_sign,
        dist_joint=est.dist_joint, dist_order=est.dist_order,
        theta0=est.theta0, gamma=est.gamma, centre=est.centre, half_width=est.half_width, group=est.group,
        eps=eps, q_exp=q_exp, group_names=est.group_names,
        dphi=np.asarray(dphi, float), ddphi=np.asarray(ddphi, float), dd=np.asarray(dd, float),
        residue_elapsed=(g.residue_window == "elapsed" and robust_mode == "bounds"),
        order_phi=est.order, order_d=est.r, boundary_layer=g.boundary_layer,
        feedforward_desired=fam.feedforward_desired, theta_names=est.names, c_phi=c_phi, c_d=c_d,
        lookahead=int(g.lookahead), prediction=g.prediction, reexpand=fam.reexpand,
    )


def _controlled_joints(scenario: Scenario, plant: Plant, model) -> tuple[np.ndarray, np.ndarray, bool]:
    """(the controlled plant joints, the open-loop torque of every plant joint, whether the design model is the
    plant's), with the desired motion checked: one signal per controlled joint."""
    c = scenario.control
    joints = np.asarray(c.joints or range(plant.n), dtype=np.int64)
    if any(j < 0 or j >= plant.n for j in joints):
        raise ScenarioError(f"control.joints: entries must be in 0..{plant.n - 1}")
    n = joints.shape[0]
    if model.n != n:
        raise ScenarioError(f"control.design_model: {model.name!r} has {model.n} joint(s) but control.joints selects {n}")
    same_model = model.name == plant.model.name and n == plant.n
    open_loop = np.asarray(c.open_loop_torque or [0.0] * plant.n, float)
    if open_loop.shape[0] != plant.n:
        raise ScenarioError(f"control.open_loop_torque: needs {plant.n} entries (one per plant joint)")
    if c.motion:
        if c.desired:
            raise ScenarioError("control.motion: exclusive with control.desired (the trajectory is one or the other)")
        return joints, open_loop, same_model
    if len(c.desired) != n:
        raise ScenarioError(f"control.desired: needs {n} signal(s), one per controlled joint, got {len(c.desired)}")
    for a, sig in enumerate(c.desired):
        sig.check(f"control.desired[{a}]")
    return joints, open_loop, same_model


def desired_bank(scenario: Scenario, n: int, Ts: float, lookahead: int = 0) -> SineBank | MotionBank:
    """The desired trajectory of the n controlled joints: ``control.desired``'s signals, or ``control.motion``'s
    jerk-limited motion generated online at the control period Ts (scenarios/_motion.py), over the run and its lookahead."""
    c = scenario.control
    if c.motion:
        return MotionBank(c.motion, n, Ts, horizon=scenario.loop.duration + lookahead * Ts)
    return SineBank(c.desired)


@dataclass(frozen=True)
class _Estimates:
    """θ's entries in order: the Taylor coefficients k_i[param] (4), the friction, the disturbance's l_j[d_a] (8)."""
    names: tuple[str, ...]
    group: np.ndarray  # int, projection group per entry
    group_names: tuple[str, ...]
    gamma: np.ndarray
    centre: np.ndarray
    half_width: np.ndarray
    theta0: np.ndarray
    coef_param: np.ndarray  # int, per Taylor entry: parameter index j
    coef_order: np.ndarray  # int, per Taylor entry: order i
    fric_col: np.ndarray  # int, friction columns estimated or used
    dist_joint: np.ndarray  # int, per disturbance entry: controlled-joint index
    dist_order: np.ndarray  # int, per disturbance entry: order j
    order: np.ndarray  # int, p_j per parameter
    r: int


def _estimates(fam: Family, g: Gains, model, plant: Plant, joints: np.ndarray, wk) -> _Estimates:
    """What the controller estimates (or fixes): each entry's gain, set and initial value, named, in θ's order."""
    n = joints.shape[0]
    pnames = model.parameter_names
    adaptive = fam.adaptive
    p_j, r = fam.orders(g, pnames)
    order = np.array(p_j, dtype=np.int64)
    if any(p < 1 for p in order):
        raise ScenarioError(f"{wk('order')}: every order p must be an integer >= 1")
    if r < 0:
        raise ScenarioError(f"{wk('disturbance_order')}: must be an integer >= 0")
    if g.friction not in ("estimate", "known", "none"):
        raise ScenarioError(f"{wk('friction')}: must be 'estimate', 'known' or 'none', got {g.friction!r}")
    if g.friction_sign not in ("dqr", "dq"):
        raise ScenarioError(f"{wk('friction_sign')}: must be 'dqr' or 'dq', got {g.friction_sign!r}")
    friction = g.friction if adaptive else ("known" if g.friction == "estimate" else g.friction)
    fnames = model.friction_names
    fric_col = np.arange(2 * n, dtype=np.int64) if friction != "none" else np.zeros(0, np.int64)
    true_fric = np.concatenate([plant.friction[:plant.n][joints], plant.friction[plant.n:][joints]])

    theta0: list[float] = []
    centre: list[float] = []
    hw: list[float] = []
    group: list[int] = []
    gamma: list[float] = []
    names: list[str] = []
    group_names: list[str] = []

    def add(gm, ce, h, x0):
        gamma.append(gm)
        centre.append(ce)
        hw.append(h)
        theta0.append(x0)

    def gid(label):
        if label not in group_names:
            group_names.append(label)
        return group_names.index(label)

    coef_param, coef_order = [], []
    for i in range(int(order.max())):
        for j, pn in enumerate(pnames):
            if order[j] <= i:
                continue
            coef_param.append(j)
            coef_order.append(i)
            names.append(f"k{i}[{pn}]")
            group.append(gid(f"k{i}"))
            if adaptive:
                gm, ce, h, x0 = _entry(g, pn, i, wk)
            else:
                nom = g.nominal.get(pn)
                if nom is None:
                    raise MissingGainError(f"{wk('nominal')}.{pn}: needed (the {fam.name} controller uses nominal parameters)")
                gm, ce, h, x0 = 0.0, nom, WIDE, nom
            add(gm, ce, h, x0)
    for e in fric_col:
        fn = fnames[e]
        names.append(f"friction[{fn}]")
        group.append(gid("friction"))
        if friction == "estimate":
            gm, ce, h, x0 = _entry(g, fn, 0, wk)
        else:
            gm, ce, h, x0 = 0.0, float(true_fric[e]), WIDE, float(true_fric[e])
        add(gm, ce, h, x0)
    dist_joint, dist_order = [], []
    for j in range(r):
        for a in range(n):
            dn = f"d{a + 1}"
            dist_joint.append(a)
            dist_order.append(j)
            names.append(f"l{j}[{dn}]")
            group.append(gid(f"l{j}"))
            if fam.rate_state and j == 1:  # the rate state: no projection set (docs/method.md (B4))
                gm, ce, h, x0 = _rate_entry(g, dn, wk, fam.name)
            else:
                gm, ce, h, x0 = _entry(g, dn, j, wk)
            add(gm, ce, h, x0)
    return _Estimates(names=tuple(names), group=np.asarray(group, dtype=np.int64), group_names=tuple(group_names),
                      gamma=np.asarray(gamma, float), centre=np.asarray(centre, float), half_width=np.asarray(hw, float),
                      theta0=np.asarray(theta0, float), coef_param=np.asarray(coef_param, np.int64),
                      coef_order=np.asarray(coef_order, np.int64), fric_col=fric_col,
                      dist_joint=np.asarray(dist_joint, np.int64), dist_order=np.asarray(dist_order, np.int64),
                      order=order, r=r)


def _projection_groups(g: Gains, est: _Estimates, wk) -> tuple[np.ndarray, np.ndarray]:
    """(eps, q) per projection group (12), each group's initial estimates checked inside its set (P <= 1)."""
    if not 0.0 < g.eps < 1.0:
        raise ScenarioError(f"{wk('eps')}: must satisfy 0 < eps < 1, got {g.eps}")
    if g.q_exponent < 2.0:
        raise ScenarioError(f"{wk('q_exponent')}: must be >= 2, got {g.q_exponent}")
    n_groups = len(est.group_names)
    eps = np.full(n_groups, g.eps)
    q_exp = np.full(n_groups, g.q_exponent)
    for k in range(n_groups):
        idx = est.group == k
        P = projection_function(est.theta0[idx], est.centre[idx], est.half_width[idx], eps[k], q_exp[k])
        if P > 1.0:
            raise ScenarioError(f"{wk('initial')}: the initial estimates of group {est.group_names[k]} lie outside "
                                f"their projection set (P = {P:.3g} > 1)")
    return eps, q_exp


def _interval(fam: Family, g: Gains, Ts: float, wk) -> tuple[int, float, Reset]:
    """(samples in an interval T (0: never reset), T in seconds, the boundary rule) of the controller."""
    if fam.intervals:
        reset = Reset.parse(g.reset, wk("reset"))
        ratio = g.interval / Ts
        k = round(ratio)
        if k < 1 or abs(ratio - k) > 1e-6 * max(1.0, ratio):
            raise ScenarioError(f"{wk('interval')}: T must be a whole number (>= 1) of control periods {Ts:g} s, got {g.interval:g} s")
        if k > MAX_INTERVAL:
            raise ScenarioError(f"{wk('interval')}: T = {g.interval:g} s is {k:.3g} control periods; at most {MAX_INTERVAL:.0e}")
        return int(k), k * Ts, reset
    return 0, math.inf, Reset.parse(g.reset, wk("reset"))


def _law_options(fam: Family, g: Gains, wk) -> str:
    """The lookahead, prediction, residue window and boundary layer checked; returns the robust term's mode ("off"
    for a family without one)."""
    if isinstance(g.lookahead, bool) or g.lookahead < 0:
        raise ScenarioError(f"{wk('lookahead')}: must be an integer >= 0 (samples), got {g.lookahead!r}")
    if g.prediction not in ("desired", "model"):
        raise ScenarioError(f"{wk('prediction')}: must be 'desired' or 'model', got {g.prediction!r}")
    if g.prediction == "model" and g.lookahead > MAX_SENT:
        raise ScenarioError(f"{wk('lookahead')}: at most {MAX_SENT} samples with prediction = 'model', got {g.lookahead}")
    robust_mode = g.robust if fam.has_robust_term else "off"
    if robust_mode not in ("bounds", "given", "off"):
        raise ScenarioError(f"{wk('robust')}: must be 'bounds', 'given' or 'off', got {g.robust!r}")
    if g.residue_window not in ("interval", "elapsed"):
        raise ScenarioError(f"{wk('residue_window')}: must be 'interval' or 'elapsed', got {g.residue_window!r}")
    if g.boundary_layer < 0:
        raise ScenarioError(f"{wk('boundary_layer')}: must be >= 0 (0 = sgn), got {g.boundary_layer}")
    return robust_mode


def _residue_bounds(fam: Family, g: Gains, robust_mode: str, scenario: Scenario, plant: Plant, model, joints, same_model: bool,
                    est: _Estimates, T_residue: float, wk):
    """(dphi, ddphi, dd, c_phi, c_d): the robust term's bounds: none ("off"), given, the worst-case bounds of (22),
    or the residue bounds (5), (7), (9) over ``T_residue`` from c_p and c_r."""
    pnames = model.parameter_names
    m = len(pnames)
    n = joints.shape[0]
    order, r = est.order, est.r
    c_phi = np.zeros(m)
    c_d = np.zeros(n)
    H = scenario.loop.duration  # expression signals are bounded over the run [0, duration]
    phi_bounds: dict[int, np.ndarray] = {}

    def phi_bound(p: int, j: int) -> float:
        """sup |d^p phi_j / dt^p| over the run; the whole vector computed once per order p, not once per j."""
        if p not in phi_bounds:
            phi_bounds[p] = plant.phi.derivative_bound(p, H)
        return phi_bounds[p][j]

    dist_bank = SineBank([plant.dist.signals[j] for j in joints]) if same_model else None
    if robust_mode == "off":
        dphi, ddphi, dd = np.zeros(m), np.zeros(m), np.zeros(n)
    elif robust_mode == "given":
        dphi = _vec(g.residue.get("phi"), m, f"{wk('residue')}.phi")
        ddphi = _vec(g.residue.get("phi_rate"), m, f"{wk('residue')}.phi_rate")
        dd = _vec(g.residue.get("d"), n, f"{wk('residue')}.d")
    elif fam.robust == "worst-case":
        dphi = np.array([_known(g.parameter_error, pn, lambda j=j: _sup_error(plant, j, g.nominal[pnames[j]], H),
                                same_model, f"{wk('parameter_error')}") for j, pn in enumerate(pnames)])
        ddphi = np.array([_known(g.parameter_rate, pn, lambda j=j: phi_bound(1, j),
                                 same_model, f"{wk('parameter_rate')}") for j, pn in enumerate(pnames)])
        if g.disturbance_bound:
            dd = _vec(g.disturbance_bound, n, f"{wk('disturbance_bound')}")
        elif dist_bank is not None:
            dd = dist_bank.derivative_bound(0, H)
        else:
            raise MissingGainError(f"{wk('disturbance_bound')}: needed (the true disturbance is not a known signal of the design model)")
    else:
        c_phi = np.array([_known(g.derivative_bound, pn, lambda j=j: phi_bound(int(order[j]), j),
                                 same_model, f"{wk('derivative_bound')}") for j, pn in enumerate(pnames)])
        if g.disturbance_derivative_bound:
            c_d = _vec(g.disturbance_derivative_bound, n, f"{wk('disturbance_derivative_bound')}")
        elif dist_bank is not None:
            c_d = dist_bank.derivative_bound(r, H)
        else:
            raise MissingGainError(f"{wk('disturbance_derivative_bound')}: needed (c_r of the disturbance seen by the design model)")
        dphi = np.array([residue_bound(c_phi[j], T_residue, int(order[j])) for j in range(m)])  # (5)
        ddphi = np.array([residue_rate_bound(c_phi[j], T_residue, int(order[j])) for j in range(m)])  # (7)
        dd = np.array([residue_bound(c_d[a], T_residue, r) if r > 0 else c_d[a] for a in range(n)])  # (9)
    return dphi, ddphi, dd, c_phi, c_d


# the per-coefficient tables of [control.gains] and [controllers.NAME]: which names each accepts
PARAMETER_TABLES = ("order", "derivative_bound", "nominal", "parameter_error", "parameter_rate")
COEFFICIENT_TABLES = ("gamma", "sets", "initial")  # also the friction and disturbance estimates
RESIDUE_KEYS = ("phi", "phi_rate", "d")


def coefficient_names(model, n: int | None = None) -> dict[str, tuple[str, ...]]:
    """{table: the keys it accepts} on design model ``model`` (``n`` controlled joints, default the model's)."""
    n = model.n if n is None else n
    params = tuple(model.parameter_names)
    every = params + tuple(model.friction_names) + tuple(f"d{a + 1}" for a in range(n))
    return {**{t: params for t in PARAMETER_TABLES}, **{t: every for t in COEFFICIENT_TABLES}, "residue": RESIDUE_KEYS}


def _check_coefficient_tables(scenario: Scenario, name: str, g: Gains, model, n: int) -> None:
    """Every key of a per-coefficient table is one of the design model's names: a misspelt gain or a set for a
    coefficient that does not exist is an error naming the nearest valid key, never silently left out."""
    from ..scenarios._schema import _suggest
    own = scenario.controllers[name].table() if name in scenario.controllers else {}
    for table, allowed in coefficient_names(model, n).items():
        for key in getattr(g, table):
            if key in allowed:
                continue
            mine = isinstance(own.get(table), dict) and key in own[table]
            where = f"controllers.{name}.{table}" if mine else f"control.gains.{table}"
            what = "keys" if table == "residue" else f"coefficients of the {model.name} design model"
            raise ScenarioError(f"{where}: unknown key {key!r}{_suggest(key, allowed)}; allowed: {', '.join(allowed)} ({what})")


def _per_joint(values, n, where):
    if len(values) == 0:
        raise MissingGainError(f"{where}: needs {n} value(s), one per controlled joint, got none")
    v = np.asarray(values, float)
    if v.shape != (n,):
        raise ScenarioError(f"{where}: needs {n} value(s), one per controlled joint, got {len(values)}")
    if np.any(v <= 0):
        raise ScenarioError(f"{where}: every entry must be > 0 (a positive definite diagonal gain)")
    return v


def _vec(values, n, where):
    if values is None:
        raise MissingGainError(f"{where}: needed")
    v = np.asarray(values, float)
    if v.shape != (n,) or np.any(v < 0):
        raise ScenarioError(f"{where}: needs {n} value(s) >= 0")
    return v


def _entry(g: Gains, key: str, i: int, wk):
    """(gamma, centre, half_width, initial) of coefficient i of ``key``."""
    gm = g.gamma.get(key)
    if gm is None or len(gm) <= i:
        error = MissingGainError if gm is None else ScenarioError  # no gain at all: not designed; a short list: a bad one
        raise error(f"{wk('gamma')}.{key}: needs a gain for coefficient {i} (a list indexed by order)")
    if gm[i] <= 0:
        raise ScenarioError(f"{wk('gamma')}.{key}[{i}]: must be > 0")
    st = g.sets.get(key)
    if st is None or len(st.centre) <= i:
        error = MissingGainError if st is None else ScenarioError
        raise error(f"{wk('sets')}.{key}: needs centre and half_width for coefficient {i}")
    st.check(f"{wk('sets')}.{key}")
    x0 = g.initial.get(key)
    x = st.centre[i] if x0 is None or len(x0) <= i else x0[i]
    return gm[i], st.centre[i], st.half_width[i], x


def _rate_entry(g: Gains, key: str, wk, name: str):
    """(gamma, centre, half_width, initial) of the rate state l1 of controller ``name`` (a family with ``rate_state``:
    slotine-li-bias-rate): gamma.KEY[1], no set.

    The rate gain is the coefficient of ``dl1/dt = gamma_1 s`` (B1), not the paper's ``gamma_1 tau s`` (tau = t - t0):
    taken from the controller's own table as it is, or converted from the shared one by
    :func:`tvadapt.controllers._slotine_li._rate_gains_from_taylor` (docs/method.md (B5)).
    """
    gm = g.gamma.get(key)
    if gm is None or len(gm) < 2:
        error = MissingGainError if gm is None else ScenarioError
        raise error(f"{wk('gamma')}.{key}: {name} needs [gamma_0, gamma_1] (bias and rate gains)")
    if gm[1] <= 0:
        raise ScenarioError(f"{wk('gamma')}.{key}[1]: must be > 0")
    x0 = g.initial.get(key)
    return gm[1], 0.0, WIDE, (x0[1] if x0 is not None and len(x0) > 1 else 0.0)


def _known(table, key, compute, same_model, where):
    if key in table:
        if table[key] < 0:
            raise ScenarioError(f"{where}.{key}: must be >= 0")
        return float(table[key])
    if not same_model:
        raise MissingGainError(f"{where}.{key}: needed (the design model differs from the plant, so it cannot be computed)")
    return float(compute())


def _sup_error(plant: Plant, j: int, nominal: float, horizon: float) -> float:
    """sup |phi_j - nominal| (triangle inequality over the sines and ramps; exact for an expression alone).

    With phi from physical quantities (``phi_j = phi0_j + sum_k B_jk p_k``, :class:`~tvadapt.scenarios._signals.AffineBank`):
    ``|B_j1| sup |p_1 - c|`` with ``c = (nominal - phi0_j) / B_j1`` for one quantity (exact as for a signal of
    its own), the triangle inequality over several, ``|phi0_j - nominal|`` for a parameter no quantity moves."""
    phi = plant.phi
    if phi.signals is None:
        row = np.asarray(phi.B)[j]
        acting = np.flatnonzero(row)
        if acting.size == 0:
            return abs(float(phi.phi0[j]) - nominal)
        if acting.size == 1:
            k = int(acting[0])
            sub = SineBank([phi.physical.signals[k]])
            return abs(float(row[k])) * _sup_error_of(sub, 0, (nominal - float(phi.phi0[j])) / float(row[k]), horizon)
        bound = phi.physical.derivative_bound(0, horizon)
        return abs(float(phi.phi0[j]) - nominal) + float(np.abs(row) @ bound)
    return _sup_error_of(phi, j, nominal, horizon)


def _sup_error_of(bank: SineBank, j: int, nominal: float, horizon: float) -> float:
    """sup |s_j - nominal| over [0, horizon] of the signal ``j`` of ``bank``."""
    s = bank.signals[j]
    ex = bank.exprs[j]
    if ex is None:  # exact for ramps (signals.ramp_sup) and single sines: the shifted signal's own bound
        import dataclasses
        return float(SineBank([dataclasses.replace(s, offset=s.offset - nominal)]).derivative_bound(0)[0])
    rest = float(np.sum(np.abs(s.amplitude))) + sum(abs(r.change) for r in s.ramps)
    return ex.shifted_bound(s.offset - nominal, horizon) + rest
