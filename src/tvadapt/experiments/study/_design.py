"""What the study sweeps: the scenario variants, the axes, and the design (settings) of each grid point.

A *variant* is a built-in scenario with a few settings and the numbers the gains rule needs
(:mod:`._gains`): w0 (fixed per variant, so the study isolates T, p, r and the boundary rule),
the design inertia, and the projection sets and derivative bounds of every coefficient order
the axes reach (set explicitly: the controller factory ignores gain and set entries beyond the
order and refuses lists that are too short, so a truncated list would silently change nothing
and a short one fail). A *sub-study* is one variant with one boundary rule: one sweep, whose
points are the (T, p, r) designs. One sweep per rule, so that a rule that appears later (helper
L's ``smooth``) is a new folder and the other sweeps resume untouched.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..._errors import ScenarioError
from ...controllers import _taylor_adaptive
from ...engine._pack import Reset
from ._gains import NoDesign, disturbance_gains, parameter_gains, regressor_moments

TAYLOR = _taylor_adaptive.TAYLOR_ADAPTIVE.name

RULES = tuple(r.value for r in Reset)  # every boundary rule, by its name


@dataclass(frozen=True)
class Variant:
    """A scenario variant of the study, with what the gains rule needs for it."""

    scenario: str  # built-in scenario name
    settings: dict  # applied to the scenario first (e.g. {"loop.delay": 1})
    param: str  # the time-varying parameter whose order p is swept
    centre: tuple  # projection-set centre of k0..k2 of that parameter
    half_width: tuple  # half widths of k0..k2: about twice sup|phi^(i)| / i! of the truth
    w0: float  # rad/s: where the averaged s-loop's poles go
    inertia: tuple = ()  # kg m^2, the design inertia of the rule per controlled joint (the scenario's)
    dist_half_width: tuple = ()  # per controlled joint, half widths of l0..l2: about twice sup|d^(j)| / j!
    derivative_bound: dict = field(default_factory=dict)  # p -> c_p of the parameter (when the design model is not the plant's)
    disturbance_bound: dict = field(default_factory=dict)  # r -> c_r of the disturbance
    initial: tuple | None = None  # initial estimates of k0..k2 (None: the set centres)
    T_samples: tuple = (1, 2, 5, 10, 20, 50)
    orders: tuple = (1, 2, 3)
    dist_orders: tuple = (1, 2, 3)
    note: str = ""
    r0_own: bool = False  # r = 0 allowed: the scenario's own Kv (whose rule counts the parameter estimators as a pole)
    sparse: tuple | None = None  # (T_samples, orders) where r > 0 is run (a cheaper grid for a slow scenario)


# Sets: single link I = 3 + 1.5 sin(4 pi t): sup|I'| = 18.8, sup|I''|/2 = 118 -> 40, 250 (the scenario's
# k1 set, and the same 2.1x margin for k2); d = 120 sin(3 pi t): sup|d'| = 1131, sup|d''|/2 = 5330 -> 2500,
# 12000. Two-link: I(t) ~ 2.89 + 0.1125 cos(2 q2) at dq2 ~ 20 rad/s (scenario comment): sup|I'| = 4.5,
# sup|I''| = 180, sup|I'''| = 7200 -> c_p 5, 200 (the scenario's), 8000; k2 set 200 (~2.2 x 90);
# d ~ 140 sin(q2) -> c_r 3000, 6e4, 1.2e6 (the scenario's r = 3 value), sets as the scenario's.
# Filling arm: m_p in [0, 3] kg with sup|m_p'| = 2.8 kg/s, sup|m_p''|/2 = 2.2 kg/s^2 -> sets 8, 10.
VARIANTS = {
    "single-link": Variant("paper-single-link", {}, "I", (3.0, 0.0, 0.0), (2.5, 40.0, 250.0), w0=80.0, inertia=(3.0,),
                           dist_half_width=((250.0, 2500.0, 12000.0),)),
    "two-link": Variant("paper-two-link", {}, "I", (2.9, 0.0, 0.0), (1.0, 20.0, 200.0), w0=100.0, inertia=(2.9,),
                        dist_half_width=((300.0, 10000.0, 150000.0),),
                        derivative_bound={1: 5.0, 2: 200.0, 3: 8000.0}, disturbance_bound={1: 3000.0, 2: 6e4, 3: 1.2e6}),
    # w0 = 50 rad/s with the delay: at the no-delay w0 = 100 the delayed loop saturates link 1 (docs/method.md)
    "two-link-delay": Variant("paper-two-link", {"loop.delay": 1}, "I", (2.9, 0.0, 0.0), (1.0, 20.0, 200.0), w0=50.0,
                              inertia=(2.9,), dist_half_width=((300.0, 10000.0, 150000.0),),
                              derivative_bound={1: 5.0, 2: 200.0, 3: 8000.0}, disturbance_bound={1: 3000.0, 2: 6e4, 3: 1.2e6}),
    # No disturbance acts on the filling arm, and its own rule (scenario comment) counts the parameter
    # estimators as the second pole: r = 0 keeps the scenario's Kv = 2 I_a w0. With r >= 1 the disturbance
    # polynomial (which then absorbs the model error and the payload's effect) gets the rule's Kv and gains
    # per joint, I_a the scenario's smallest joint inertias, the parameter gains unchanged. T from 1 ms to
    # 0.5 s (the scenario's is 0.1 s; the payload changes over 2-3 s). Sets of l_j: about the scenario's l0 sets
    # times (5 rad/s)^j / j!, the rate of the arm's ramps. r > 0 on a sparser grid: a run costs ~1 s.
    "filling-arm": Variant("filling-arm", {}, "m_p", (1.5, 0.0, 0.0), (2.5, 8.0, 10.0), w0=100.0,
                           inertia=(0.783, 0.0976, 0.00382),
                           dist_half_width=((50.0, 250.0, 625.0), (30.0, 150.0, 375.0), (8.0, 40.0, 100.0)),
                           initial=(0.0, 0.0, 0.0), T_samples=(1, 10, 20, 50, 100, 200, 500), dist_orders=(0, 1, 2, 3),
                           r0_own=True, sparse=((1, 10, 100, 500), (1, 2)),
                           note="r = 0 with the scenario's own Kv and gains; r >= 1 at T in 1, 10, 100, 500 samples and p in 1, 2"),
}


@dataclass(frozen=True)
class Axes:
    """The study's axes; per-variant defaults where a field is None."""

    T_samples: tuple | None = None
    orders: tuple | None = None
    dist_orders: tuple | None = None
    rules: tuple = RULES


def parse_only(only) -> list[str]:
    """``--only NAME,...``: variant names (all rules) or sub-study names ``VARIANT__RULE``; one-line errors."""
    if only is None:
        return []
    items = [s.strip() for part in ([only] if isinstance(only, str) else only) for s in str(part).split(",") if s.strip()]
    if not items:
        raise ScenarioError("--only: expected NAME[,NAME...]")
    allowed = list(VARIANTS) + [f"{v}__{r}" for v in VARIANTS for r in RULES]
    for it in items:
        if it not in allowed:
            import difflib
            near = difflib.get_close_matches(it, allowed, n=1)
            raise ScenarioError(f"--only {it}: unknown sub-study{f' (did you mean {near[0]!r}?)' if near else ''}; "
                                f"allowed: {', '.join(VARIANTS)} or VARIANT__RULE with RULE in {', '.join(RULES)}")
    return items


def check_axes(axes: Axes) -> None:
    """One-line errors on bad axes: T whole samples >= 1, 1 <= p <= 3, 0 <= r <= 3, known rules, no repeats."""
    def ints(name, vals, lo, hi):
        if vals is None:
            return
        if not isinstance(vals, (list, tuple)) or not vals:
            raise ScenarioError(f"study axes: {name} must be a non-empty list, got {vals!r}")
        for v in vals:
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ScenarioError(f"study axes: {name} entries must be whole numbers in {lo}..{hi}, got {v!r}")
        if len(set(vals)) != len(vals):
            raise ScenarioError(f"study axes: {name} has repeated entries: {list(vals)}")
    ints("T_samples (the interval in whole samples)", axes.T_samples, 1, 10_000)
    ints("orders (p)", axes.orders, 1, 3)
    ints("dist_orders (r)", axes.dist_orders, 0, 3)
    if not axes.rules or len(set(axes.rules)) != len(axes.rules):
        raise ScenarioError(f"study axes: rules must be a non-empty list without repeats, got {list(axes.rules)!r}")
    for r in axes.rules:
        if r not in RULES:
            raise ScenarioError(f"study axes: unknown boundary rule {r!r}; allowed: {', '.join(RULES)}")


def sub_studies(only=None, axes: Axes | None = None) -> list[tuple[str, str, str]]:
    """[(name, variant, rule)] in a fixed order, filtered by ``only``."""
    axes = axes or Axes()
    check_axes(axes)
    sel = parse_only(only)
    out = []
    for v in VARIANTS:
        for rule in axes.rules:
            name = f"{v}__{rule}"
            if not sel or v in sel or name in sel:
                out.append((name, v, rule))
    return out


def variant_axes(v: Variant, axes: Axes) -> tuple[tuple, tuple, tuple]:
    T = axes.T_samples or v.T_samples
    p = axes.orders or v.orders
    r = axes.dist_orders or v.dist_orders
    if not v.r0_own and 0 in r:
        raise ScenarioError("study axes: dist_orders: r = 0 is only for the filling arm (its own Kv counts the parameter estimators)")
    return tuple(T), tuple(p), tuple(r)


def hand_made(name: str):
    """The built-in scenario ``name`` with the hand-made gains it carried before its designs (``tvadapt design``).

    The study's base: its cells replace the interval, the orders and the disturbance gains, the rest (Lambda, the
    parameter and friction gains, the sets) is the hand-made file's, so the maps measured on it stay what they were
    (docs/recommendation.md). Also the separation study's base (:mod:`tvadapt.experiments._separation` tunes each
    ``sep-*`` case from it, so docs/tuning.md's figures stay reproducible). ``scenarios/builtin/hand-made/NAME.toml``
    in the package.
    """
    from importlib import resources

    from ...scenarios import loads
    files = resources.files("tvadapt.scenarios").joinpath("builtin", "hand-made")
    names = sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))
    if name not in names:
        raise ScenarioError(f"hand_made: no hand-made scenario {name!r}; allowed: {', '.join(names)}")
    return loads(files.joinpath(f"{name}.toml").read_text(encoding="utf-8"), f"hand-made/{name}.toml")


def base_scenario(v: Variant, settings=()):
    """The variant's scenario: the hand-made one (:func:`hand_made`) with the variant's settings, then the user's ``settings``."""
    from ...scenarios._io import with_settings
    sc = hand_made(v.scenario)
    if v.settings:
        sc = with_settings(sc, dict(v.settings))
    if settings:
        sc = with_settings(sc, settings)
    return sc


def points(v: Variant, sc, axes: Axes) -> tuple[list[dict], list[dict]]:
    """(designs, no_designs): one settings dict per (T, p, r) the rule can design, and the (T, p, r, why) it cannot."""
    from ...controllers._build import control_period, effective_gains
    from ...scenarios._robot import design_model
    from ...scenarios._signals import SineBank

    Ts = control_period(sc)
    model = design_model(sc)
    if v.param not in model.parameter_names:
        raise ScenarioError(f"study: variant parameter {v.param!r} is not one of {', '.join(model.parameter_names)}")
    y1sq, y12, y2sq = regressor_moments(model, SineBank(sc.control.desired), sc.loop.duration)[v.param]
    g = effective_gains(sc, TAYLOR)
    gamma0 = g.gamma[v.param][0]
    T_axis, p_axis, r_axis = variant_axes(v, axes)
    designs, none = [], []
    for r in r_axis:
        for p in p_axis:
            for N in T_axis:
                T = N * Ts
                pt = {"control.gains.interval": T, "control.gains.order": {v.param: p}, "control.gains.disturbance_order": r,
                      f"control.gains.gamma.{v.param}": parameter_gains(gamma0, y1sq, y12, y2sq, p, T),
                      f"control.gains.sets.{v.param}": {"centre": list(v.centre[:p]), "half_width": list(v.half_width[:p])}}
                if v.initial is not None:
                    pt[f"control.gains.initial.{v.param}"] = list(v.initial[:p])
                if v.derivative_bound:
                    pt[f"control.gains.derivative_bound.{v.param}"] = v.derivative_bound[p]
                if r > 0 and v.sparse and (N not in v.sparse[0] or p not in v.sparse[1]):
                    continue
                if r == 0:  # the scenario's own Kv and (unused) disturbance entries, so every point sets the same keys
                    pt["control.gains.Kv"] = list(g.Kv)
                    for a in range(len(v.inertia)):
                        pt[f"control.gains.gamma.d{a + 1}"] = list(g.gamma[f"d{a + 1}"])
                        st = g.sets[f"d{a + 1}"]
                        pt[f"control.gains.sets.d{a + 1}"] = {"centre": list(st.centre), "half_width": list(st.half_width)}
                else:
                    try:
                        designed = [disturbance_gains(ia, v.w0, r, N, Ts) for ia in v.inertia]
                    except NoDesign as exc:
                        none.append({"T_samples": N, "p": p, "r": r, "why": str(exc)})
                        continue
                    pt["control.gains.Kv"] = [kv for kv, _ in designed]
                    for a, (_, gl) in enumerate(designed):
                        pt[f"control.gains.gamma.d{a + 1}"] = gl
                        pt[f"control.gains.sets.d{a + 1}"] = {"centre": [0.0] * r, "half_width": list(v.dist_half_width[a][:r])}
                if v.disturbance_bound:
                    pt["control.gains.disturbance_derivative_bound"] = [v.disturbance_bound[max(r, 1)]]
                designs.append(pt)
    return designs, none


def label(row, v: Variant, Ts: float) -> tuple[int, int, int]:
    """(T in samples, p, r) of a table row (its swept columns)."""
    N = int(round(float(row["control.gains.interval"]) / Ts))
    order = row["control.gains.order"]
    return N, int(order[v.param]), int(row["control.gains.disturbance_order"])
