"""From a Lagrangian to the model contract's matrices, symbolically (SymPy).

Given coordinates q, kinetic energy T(q, dq) and potential energy V(q), both linear in the
parameter symbols phi, the equations of motion (1) are

    M(q, phi) = d^2 T / d dq^2,                 g(q, phi) = dV/dq,
    C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) dq_i           (Christoffel symbols)

and, because M, C and g are linear in phi, the regressors of (2) are their Jacobians:
``Y1 = d(M ddqr + C dqr + g)/d phi`` and ``Y2 = d(M x)/d phi``. With this C, dM/dt - 2C is
skew-symmetric for constant phi, and dM/dt - 2C - M(q, dphi) for time-varying phi (Property III).

Every term of T and V must be linear in phi: a term that is not (``m*l**2`` with both unknown,
``sin(m)``) is a one-line :class:`SymbolicError` naming it. Terms with no unknown parameter at all
(from known, substituted numbers) are gathered as the column of one extra parameter named
``known`` whose true value is 1: the contract is ``Y1 phi``, linear without a constant, so the
known dynamics ride on a parameter the controller can hold at 1 (a zero gain or a tight set).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from ._error import SymbolicError

KNOWN = "known"


@dataclass
class Derived:
    """The symbolic model: every matrix over plain symbols q_i, dq_i, dqr_i, ddqr_i, x_i and phi_j."""

    n: int
    q: list
    dq: list
    dqr: list
    ddqr: list
    x: list
    phi: list                      # parameter symbols, in the model's order
    M: sp.Matrix
    C: sp.Matrix
    g: sp.Matrix
    V: sp.Expr
    Y1: sp.Matrix
    Y2: sp.Matrix
    time_varying: tuple = ()
    base: dict = field(default_factory=dict)   # parameter name -> its combination of the full set
    phi0: list = field(default_factory=list)   # affine physical map phi = phi0 + B p
    B: list = field(default_factory=list)
    physical_names: tuple = ()
    notes: tuple = ()
    K: Any = None  # base.reduce_to_base: the map from the full parameter set to the base parameters


def _plain_coordinates(q, dq):
    """Coordinates as plain symbols: q given as functions q_i(t) (then dq = dq_i/dt) or as symbols with dq."""
    q = list(q)
    n = len(q)
    if n == 0:
        raise SymbolicError("lagrangian_model: q must list at least one coordinate")
    qs = sp.symbols(f"q0:{n}", real=True)
    dqs = sp.symbols(f"dq0:{n}", real=True)
    subs_first, subs_then = {}, {}
    if all(isinstance(x, sp.core.function.AppliedUndef) for x in q):
        ts = {a for x in q for a in x.args}
        if len(ts) != 1 or len(q[0].args) != 1:
            raise SymbolicError("lagrangian_model: q must be functions of one variable t, e.g. sympy.Function('q1')(t)")
        t = ts.pop()
        if dq is not None:
            raise SymbolicError("lagrangian_model: give dq only when q are plain symbols (for q(t) it is dq/dt)")
        for i, x in enumerate(q):
            subs_first[sp.Derivative(x, t)] = dqs[i]
            subs_then[x] = qs[i]
    elif all(isinstance(x, sp.Symbol) for x in q):
        if dq is None or len(dq) != n or not all(isinstance(x, sp.Symbol) for x in dq):
            raise SymbolicError("lagrangian_model: with plain symbols for q, give dq as as many plain symbols")
        for i in range(n):
            subs_then[q[i]] = qs[i]
            subs_then[dq[i]] = dqs[i]
    else:
        raise SymbolicError("lagrangian_model: q must be all sympy functions of t or all sympy symbols")

    def convert(expr):
        expr = sp.sympify(expr)
        return expr.subs(subs_first).subs(subs_then)
    return list(qs), list(dqs), convert


def linear_split(expr, params, what: str):
    """``expr = sum_j params_j * coeff_j + rest`` with ``rest`` free of params; else a SymbolicError naming the term."""
    coeffs = {p: sp.Integer(0) for p in params}
    rest = sp.Integer(0)
    pset = set(params)
    for term in sp.Add.make_args(sp.expand(expr)):
        present = [p for p in params if term.has(p)]
        if not present:
            rest += term
            continue
        if len(present) > 1:
            raise SymbolicError(f"{what} is not linear in the parameters: the term {term} has {', '.join(map(str, present))}")
        p = present[0]
        c = sp.diff(term, p)
        if c.free_symbols & pset or sp.expand(term - c * p) != 0:
            raise SymbolicError(f"{what} is not linear in the parameter {p}: the term {term}")
        coeffs[p] += c
    return coeffs, rest


def christoffel(M, q, dq):
    n = len(q)
    C = sp.zeros(n, n)
    dM = [M.diff(qi) for qi in q]
    for k in range(n):
        for j in range(n):
            C[k, j] = sum(sp.Rational(1, 2) * (dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) * dq[i] for i in range(n))
    return C


def derive(q, T, V, parameters, known=None, dq=None, time_varying=()) -> Derived:
    """The symbolic model of a Lagrangian ``T - V`` linear in ``parameters`` (see the module docstring)."""
    qs, dqs, convert = _plain_coordinates(q, dq)
    n = len(qs)
    params = list(parameters)
    if not params:
        raise SymbolicError("lagrangian_model: parameters: name at least one unknown parameter (a sympy symbol)")
    if not all(isinstance(p, sp.Symbol) for p in params) or len(set(params)) != len(params):
        raise SymbolicError("lagrangian_model: parameters must be distinct sympy symbols")
    known = dict(known or {})
    for k, v in known.items():
        if k in params:
            raise SymbolicError(f"lagrangian_model: {k} is both an unknown parameter and a known number")
        try:
            float(v)
        except (TypeError, ValueError):
            raise SymbolicError(f"lagrangian_model: known value of {k} must be a number, got {v!r}") from None
    T = convert(T).subs({k: sp.Float(float(v)) for k, v in known.items()})
    V = convert(sp.sympify(V)).subs({k: sp.Float(float(v)) for k, v in known.items()})
    allowed = set(qs) | set(dqs) | set(params)
    for what, e in (("T", T), ("V", V)):
        extra = e.free_symbols - allowed
        if extra:
            raise SymbolicError(f"lagrangian_model: {what} has symbols that are neither coordinates, parameters nor known: "
                                f"{', '.join(sorted(map(str, extra)))} (give them in parameters or known)")
    if V.free_symbols & set(dqs):
        raise SymbolicError("lagrangian_model: V must not depend on the velocities")
    Tc, T0 = linear_split(T, params, "T")
    Vc, V0 = linear_split(V, params, "V")
    names = [str(p) for p in params]
    if KNOWN in names:
        raise SymbolicError(f"lagrangian_model: the parameter name {KNOWN!r} is reserved (the known part of the dynamics)")
    if T0 != 0 or any(sp.diff(V0, qi) != 0 for qi in qs):
        kp = sp.Symbol(KNOWN)
        params.append(kp)
        Tc[kp], Vc[kp] = T0, V0
    phi = list(params)

    dqr = list(sp.symbols(f"dqr0:{n}", real=True))
    ddqr = list(sp.symbols(f"ddqr0:{n}", real=True))
    x = list(sp.symbols(f"x0:{n}", real=True))
    Mj, Cj, gj = [], [], []
    for p in phi:
        Tp = Tc[p]
        H = sp.Matrix(n, n, lambda a, b, Tp=Tp: sp.diff(Tp, dqs[a], dqs[b]))
        if any(h.free_symbols & set(dqs) for h in H):
            raise SymbolicError(f"T is not quadratic in the velocities (the part multiplying {p})")
        quad = sp.expand(Tp - sp.Rational(1, 2) * (sp.Matrix(dqs).T * H * sp.Matrix(dqs))[0, 0])
        if quad != 0:
            raise SymbolicError(f"T is not a quadratic form in the velocities (the part multiplying {p} has {quad})")
        Mj.append(H)
        Cj.append(christoffel(H, qs, dqs))
        gj.append(sp.Matrix([sp.diff(Vc[p], qi) for qi in qs]))
    M = sum((p * m for p, m in zip(phi, Mj, strict=True)), sp.zeros(n, n))
    C = sum((p * c for p, c in zip(phi, Cj, strict=True)), sp.zeros(n, n))
    g = sum((p * gg for p, gg in zip(phi, gj, strict=True)), sp.zeros(n, 1))
    Vt = sum((p * Vc[p] for p in phi), sp.Integer(0))
    m = len(phi)
    Y1 = sp.zeros(n, m)
    Y2 = sp.zeros(n, m)
    for j in range(m):
        col1 = Mj[j] * sp.Matrix(ddqr) + Cj[j] * sp.Matrix(dqr) + gj[j]
        col2 = Mj[j] * sp.Matrix(x)
        for a in range(n):
            Y1[a, j] = col1[a]
            Y2[a, j] = col2[a]
    tv = tuple(str(p) for p in time_varying)
    for name in tv:
        if name not in names:
            raise SymbolicError(f"lagrangian_model: time_varying: {name} is not one of the parameters ({', '.join(names)})")
    return Derived(n=n, q=qs, dq=dqs, dqr=dqr, ddqr=ddqr, x=x, phi=phi, M=M, C=C, g=g, V=Vt, Y1=Y1, Y2=Y2,
                   time_varying=tv, base={str(p): str(p) for p in phi})


def physical_map(d: Derived, physical: dict | None):
    """phi = phi0 + B p from ``physical = {parameter: expression affine in named physical quantities}``."""
    if not physical:
        return
    names = [str(p) for p in d.phi]
    by_name = {str(k): sp.sympify(v) for k, v in physical.items()}
    for k in by_name:
        if k not in names:
            raise SymbolicError(f"lagrangian_model: physical: {k} is not one of the parameters ({', '.join(names)})")
    if KNOWN in names:
        by_name.setdefault(KNOWN, sp.Integer(1))
    missing = [k for k in names if k not in by_name]
    if missing:
        raise SymbolicError(f"lagrangian_model: physical: give every parameter's expression; missing {', '.join(missing)}")
    syms = sorted(set().union(*(e.free_symbols for e in by_name.values())), key=str)
    phi0, B = [], []
    for k in names:
        coeffs, rest = linear_split(by_name[k], syms, f"the physical expression of {k}")
        if rest.free_symbols:
            raise SymbolicError(f"the physical expression of {k} is not affine: {rest}")
        phi0.append(float(rest))
        row = []
        for s in syms:
            c = coeffs[s]
            if c.free_symbols:
                raise SymbolicError(f"the physical expression of {k} is not affine in {s}: coefficient {c}")
            row.append(float(c))
        B.append(row)
    d.phi0, d.B, d.physical_names = phi0, B, tuple(str(s) for s in syms)
