"""Scenario-level checks: relations between fields, beyond each field's own type and range."""

from __future__ import annotations

import warnings

import numpy as np

from .._errors import MissingGainError, ScenarioError, design_hint
from ..controllers._registry import CONTROLLER_NAMES, controller_names, family
from ..models import MODELS, get_model
from ._scenario import Scenario


def validate(sc: Scenario, where: str = "scenario", only: tuple[str, ...] | None = None) -> None:
    """Raise ScenarioError (one line, naming the key) on the first problem found.

    Every controller is built from the gains: the scenario's own (``controller``) and those with a
    ``[controllers.NAME]`` table must be complete; another controller may lack gains it alone needs (a baseline's
    scenario need not carry the Taylor law's gamma), then it is refused when it is run, by name
    (:class:`~tvadapt._errors.MissingGainError`, naming ``tvadapt design``); a gain given with a bad value is an
    error for every controller.
    ``only``: design just these controllers (a sweep's run, which runs one), not every controller the
    scenario can run; everything else is checked the same."""
    from .._paths import component
    from ..controllers._build import build_design
    from ..engine._faults import check_faults
    from ._plant import Plant
    try:
        component(sc.name, "name")  # it names the folders and files of the run: one safe file-name segment
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    known = controller_names()
    if sc.controller not in known:
        raise ScenarioError(f"{where}: controller: unknown name {sc.controller!r}; allowed: {', '.join(known)}")
    for name in sc.controllers:
        if name not in known:
            raise ScenarioError(f"{where}: controllers.{name}: unknown controller; allowed: {', '.join(known)}")
    p = sc.plant_spec
    from ._robot import URDF_KEYS, design_model, plant_label, plant_model
    from ._schema import Plant as PlantSpec
    if p.urdf:
        if p.model != PlantSpec.model:
            raise ScenarioError(f"{where}: plant.model: leave it out when plant.urdf is given (the model is the URDF's), "
                                f"got {p.model!r}")
        try:
            model = plant_model(p)
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
    else:
        for key in URDF_KEYS:
            if getattr(p, key) != getattr(PlantSpec(), key):
                raise ScenarioError(f"{where}: plant.{key}: only with plant.urdf (the URDF robot's {key})")
        if p.model not in MODELS:
            raise ScenarioError(f"{where}: plant.model: must be one of {', '.join(sorted(MODELS))} or a URDF file "
                                f"(plant.urdf = \"my_arm.urdf\"), got {p.model!r}")
        try:
            model = get_model(p.model)
        except ScenarioError as exc:  # a derived model that cannot be built (e.g. SymPy missing)
            raise ScenarioError(f"{where}: plant.model: {exc}") from None
    label = plant_label(p, quoted=False)
    names = set(model.parameter_names)
    physical = tuple(getattr(model, "physical_names", ()))
    if p.physical:
        if not physical:
            raise ScenarioError(f"{where}: plant.physical: the {label} model declares no physical quantities; "
                                f"give plant.parameters ({', '.join(model.parameter_names)})")
        if p.parameters:
            raise ScenarioError(f"{where}: plant.parameters: leave it out when plant.physical is given "
                                f"(phi follows from {', '.join(physical)})")
        for k in p.physical:
            if k not in physical:
                raise ScenarioError(f"{where}: plant.physical.{k}: not a physical quantity of {label}; allowed: {', '.join(physical)}")
        for k in physical:
            if k not in p.physical:
                raise ScenarioError(f"{where}: plant.physical.{k}: missing (the {label} model needs {', '.join(physical)})")
            p.physical[k].check(f"{where}: plant.physical.{k}")
    for k in ([] if p.physical else p.parameters):
        if k not in names:
            raise ScenarioError(f"{where}: plant.parameters.{k}: not a parameter of {label}; allowed: {', '.join(model.parameter_names)}")
    for k in ([] if p.physical else model.parameter_names):
        if k not in p.parameters and p.urdf:
            continue  # a URDF robot's parameter not given: the URDF's value
        if k not in p.parameters:
            raise ScenarioError(f"{where}: plant.parameters.{k}: missing (the {label} model needs {', '.join(model.parameter_names)})")
        p.parameters[k].check(f"{where}: plant.parameters.{k}")
    for i, j in enumerate(sc.control.joints):  # here, not only when a controller is built: a design builds none first
        if not 0 <= j < model.n:
            raise ScenarioError(f"{where}: control.joints[{i}]: {j} is not a joint of the plant {p.model!r} "
                                f"(its joints are 0..{model.n - 1}, 0-based)")
        if j in sc.control.joints[:i]:
            raise ScenarioError(f"{where}: control.joints[{i}]: joint {j} is named twice")
    for key in ("disturbance", "viscous", "coulomb", "q0", "dq0"):
        v = getattr(p, key)
        if v and len(v) != model.n:
            raise ScenarioError(f"{where}: plant.{key}: needs {model.n} entries (one per joint), got {len(v)}")
    dm = sc.control.design_model
    if dm and sc.control.design_urdf:
        raise ScenarioError(f"{where}: control.design_model: leave it out when control.design_urdf is given, got {dm!r}")
    if dm and dm not in MODELS:
        from ._schema import _suggest
        raise ScenarioError(f"{where}: control.design_model: unknown model {dm!r}{_suggest(dm, MODELS)}; "
                            f"allowed: {', '.join(sorted(MODELS))} (empty: the plant's)")
    if sc.control.design_urdf:
        try:
            design_model(sc)
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
    if sc.loop.torque_limit and len(sc.loop.torque_limit) != model.n:  # the run refuses it too: say so now
        raise ScenarioError(f"{where}: loop.torque_limit: needs {model.n} entries (one per plant joint), got {len(sc.loop.torque_limit)}")
    if p.simulator not in ("builtin", "mujoco"):
        raise ScenarioError(f"{where}: plant.simulator: must be 'builtin' or 'mujoco', got {p.simulator!r}")
    if p.simulator == "mujoco" and not p.mjcf:
        raise ScenarioError(f"{where}: plant.mjcf: needed with simulator = 'mujoco' (a shipped asset name or an MJCF path)")
    for body, pname in p.mujoco_bodies.items():
        if pname not in getattr(p, "physical", {}):
            raise ScenarioError(f"{where}: plant.mujoco_bodies.{body}: {pname!r} is not a key of plant.physical")
    if any(f < 0 for f in p.viscous + p.coulomb):
        raise ScenarioError(f"{where}: plant.viscous/coulomb: friction coefficients must be >= 0")
    if sc.seed < 0:
        raise ScenarioError(f"{where}: seed: must be an integer >= 0, got {sc.seed}")
    try:
        check_loop(sc)
        _check_run_length(sc)
        check_faults(sc.loop, model.n)  # noise, spikes, dropouts, slew and state limits: now, not when the run starts
        _check_signals(sc)
        _check_motion(sc, model.n)
        plant = Plant.from_spec(p)
        _check_physical(plant, sc.loop.duration)
        _check_inertia(plant, sc.loop.duration, where)
        # every built-in controller, and a registered one that the scenario names
        everyone = CONTROLLER_NAMES + tuple(c for c in dict.fromkeys((sc.controller, *sc.controllers)) if c not in CONTROLLER_NAMES)
        for name in everyone if only is None else only:
            optional = only is None and name != sc.controller and name not in sc.controllers
            if optional and family(name).needs_own_gains:
                continue  # checked when it runs (or is asked for by name): an older scenario need not carry its gains
            try:
                D = build_design(sc, name, plant)
            except MissingGainError:
                if optional:
                    continue  # a gain only this controller needs, not given: refused when it is run, by name
                raise
            _warn_outside_sets(D, plant, sc)
    except MissingGainError as exc:
        msg = exc.key if exc.key.startswith(where) else f"{where}: {exc.key}"
        raise MissingGainError(msg).with_hint(design_hint(where)) from None
    except ScenarioError as exc:
        msg = str(exc)
        raise ScenarioError(msg if msg.startswith(where) else f"{where}: {msg}") from None


MIN_INERTIA = 1e-12  # the mass matrix's smallest eigenvalue, relative to its largest (and absolute, kg m^2)
MAX_SUBSTEPS = 1_000_000  # RK4 substeps per control period: more is hours per simulated second
MAX_SAMPLES = 50_000_000  # a run's record is a few float64 arrays of this length: beyond it, memory runs out


def _check_run_length(sc: Scenario) -> None:
    from ..controllers._build import control_period
    L = sc.loop
    Ts = control_period(sc)
    if L.duration < Ts:
        raise ScenarioError(f"loop.duration: must be at least one control period ({Ts:g} s), got {L.duration:g}")
    if L.duration / Ts > MAX_SAMPLES:
        raise ScenarioError(f"loop.duration: {L.duration:g} s is {L.duration / Ts:.3g} control periods; at most {MAX_SAMPLES:.0e}")
    if L.substep > L.Ts:
        raise ScenarioError(f"loop.substep: must be <= loop.Ts ({L.Ts:g} s), got {L.substep:g}")
    if L.mode != "continuous" and L.Ts / L.substep > MAX_SUBSTEPS:
        raise ScenarioError(f"loop.substep: {L.substep:g} s is {L.Ts / L.substep:.3g} RK4 substeps per control period; "
                            f"at most {MAX_SUBSTEPS:.0e}")
    if not L.settle_time >= 0:
        raise ScenarioError(f"loop.settle_time: must be >= 0, got {L.settle_time:g}")


def _check_signals(sc: Scenario) -> None:
    """Expression signals: defined (sqrt, log, / and ** arguments) and bounded over the whole run, proved
    by interval arithmetic; the trajectory with its first two derivatives (law (10) needs ddq_d)."""
    from ._expr import Expression
    H = sc.loop.duration
    p = sc.plant_spec
    items = [(f"plant.parameters.{k}", s, 1) for k, s in p.parameters.items()]
    items += [(f"plant.disturbance[{i}]", s, 0) for i, s in enumerate(p.disturbance)]
    items += [(f"control.desired[{i}]", s, 2) for i, s in enumerate(sc.control.desired)]
    for key, sig, orders in items:
        sig.check(key)
        if not sig.expression:
            continue
        ex = Expression(sig.expression, key)
        ex.check_domain(H)
        for order in range(orders + 1):
            ex.derivative_bound(order, H)  # raises if not bounded


def _check_motion(sc: Scenario, n_plant: int) -> None:
    """``control.motion``: exclusive with ``control.desired``; its waypoints and limits (one per controlled joint), and
    every move planned by Ruckig (scenarios/_motion.py) now, not when the run starts."""
    c = sc.control
    if not c.motion:
        return
    if c.desired:
        raise ScenarioError("control.motion: exclusive with control.desired (the trajectory is one or the other)")
    from ..controllers._build import control_period
    from ._motion import MotionBank
    bank = MotionBank(c.motion, len(c.joints) if c.joints else n_plant, control_period(sc))
    bank.derivative_bound(1, 0.0)  # every move planned (its profile), each a one-line error if it cannot be


def _check_physical(plant, duration: float) -> None:
    """A physical quantity with a least value (a payload's or a link's mass: ``model.physical_minimum``, >= 0) keeps it
    along the run, at 2001 sampled times (as the mass matrix below)."""
    from ._signals import AffineBank
    minimum = getattr(plant.model, "physical_minimum", {})
    if not minimum or not isinstance(plant.phi, AffineBank):
        return
    ts = np.linspace(0.0, duration, 2001)
    values = plant.phi.physical.values(ts)
    for k, name in enumerate(plant.model.physical_names):
        if name in minimum:
            bad = np.flatnonzero(~(values[:, k] >= minimum[name]))
            if bad.size:
                raise ScenarioError(f"plant.physical.{name}: a mass, must be >= {minimum[name]:g} kg along the run, is "
                                    f"{values[bad[0], k]:.6g} at t = {ts[bad[0]]:.6g} s")


def _check_inertia(plant, duration: float, where: str) -> None:
    """The mass matrix must be positive definite along the run (Property I), at sampled times and states."""
    rng = np.random.default_rng(0)
    ts = np.linspace(0.0, duration, 2001)
    phis = plant.phi.values(ts)
    ks = range(0, ts.shape[0], 7)
    Ms = np.empty((len(ks), plant.n, plant.n))
    for i, k in enumerate(ks):
        Ms[i] = plant.model.mass_matrix(rng.uniform(-np.pi, np.pi, plant.n), phis[k])
    eig = np.linalg.eigvalsh(0.5 * (Ms + Ms.transpose(0, 2, 1)))  # one batched LAPACK call, not 286
    low, high = eig.min(axis=1), eig.max(axis=1)
    bad = np.flatnonzero(~(low > 0))
    if bad.size:
        raise ScenarioError(f"{where}: plant.parameters: the mass matrix is not positive definite at "
                            f"t = {ts[ks[bad[0]]]:.3g} s (inertias must be positive)")
    # positive but so small that M^-1 tau overflows (an inertia of 1e-300 kg m^2): no arm, and no finite run
    bad = np.flatnonzero(low < MIN_INERTIA * np.maximum(high, 1.0))
    if bad.size:
        k = bad[0]
        raise ScenarioError(f"{where}: plant.parameters: the mass matrix is nearly singular at t = {ts[ks[k]]:.3g} s "
                            f"(smallest eigenvalue {low[k]:.3g}; at least {MIN_INERTIA:g} times the largest, and {MIN_INERTIA:g})")


def _warn_outside_sets(D, plant, sc) -> None:
    """Warn when the true coefficients leave the projection sets' inner part P <= 0 (the proof then fails)."""
    if not D.adapts or plant.model.name != D.model.name:
        return
    from ..controllers._lyapunov import true_coefficients
    from ..equations._projection import projection_function
    ts = np.linspace(0.0, sc.loop.duration, 501)
    theta = true_coefficients(D, plant, ts, ts)
    polynomial = list(range(D.coef_param.shape[0]))
    polynomial += list(range(D.coef_param.shape[0] + D.fric_col.shape[0], D.n_theta))
    for e in polynomial:
        _check_1d(D, e, theta[:, e], projection_function)


def _check_1d(D, e, vals, P):
    g = D.group[e]
    lo, hi = vals.min(), vals.max()
    for v in (lo, hi):
        x = np.array([v])
        if P(x, D.centre[e:e + 1], D.half_width[e:e + 1], D.eps[g], D.q_exp[g]) > 0:
            warnings.warn(f"controllers.{D.name}: the true {D.theta_names[e]} reaches {v:.4g}, outside the inner "
                          f"projection set (P > 0); the stability proof needs it inside", stacklevel=3)
            return


def check_loop(scenario: Scenario) -> int:
    """Validate the loop settings; return the number of RK4 substeps per control period."""
    L = scenario.loop
    for key in ("duration", "Ts", "substep"):
        if not getattr(L, key) > 0:
            raise ScenarioError(f"loop.{key}: must be > 0, got {getattr(L, key)}")
    if L.mode not in ("sampled", "continuous"):
        raise ScenarioError(f"loop.mode: must be 'sampled' or 'continuous', got {L.mode!r}")
    if L.velocity not in ("measured", "difference"):
        raise ScenarioError(f"loop.velocity: must be 'measured' or 'difference', got {L.velocity!r}")
    if L.delay < 0 or L.counts_per_rev < 0 or L.velocity_cutoff < 0:
        raise ScenarioError("loop.delay, loop.counts_per_rev and loop.velocity_cutoff: must be >= 0")
    if any(x <= 0 for x in L.torque_limit):
        raise ScenarioError("loop.torque_limit: every entry must be > 0")
    if L.mode == "continuous":
        return 1
    ratio = L.Ts / L.substep
    k = round(ratio)
    if k < 1 or abs(ratio - k) > 1e-6 * ratio:
        raise ScenarioError(f"loop.substep: Ts/substep must be a whole number, got {ratio:.6g}")
    return int(k)
