"""Identifiable base parameters: drop the parameters whose regressor columns the others span.

A full set of physical parameters is often rank-deficient: the mass of link 1 of a planar arm
never appears, the mass of link 2 appears only as ``l1**2 m2`` next to link 1's inertia and as
``l1 m2`` next to link 1's first moment. Columns of Y1 (and of the potential energy) are sampled
at random states; going through the constant unknown parameters in order, each column that the
kept ones already span (relative residual below 1e-9) is dropped, and its coefficients fold it
into the kept parameters: ``Y phi = sum_kept Y_i (phi_i + sum_dropped beta_ji phi_j)``. The kept
parameter then stands for that combination (named with an ``R`` suffix, as in Khalil and
Gautier's "regrouped" parameters) and the model says which combination it estimates.

Time-varying parameters (and the constant ``known`` parameter) are never folded into others nor
others into them, even when their column lies in the span of the constant ones (a payload's
mass always does: it is a point mass on a link): their rate enters through Y2 and the Taylor
terms, and folding them would make the constant parameters vary in time. The model then notes
that the time-varying column is in the span, so the split between them is not identifiable.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ._derive import KNOWN, Derived

SAMPLES = 40        # random states; each gives n rows of Y1 and one of V
RANK_TOL = 1e-9     # relative residual below which a column counts as spanned (round-off is ~1e-14)


def _format(coeff: float) -> str:
    return f"{float(f'{coeff:.12g}'):.12g}"


def _columns(d: Derived, rng) -> np.ndarray:
    syms = d.q + d.dq + d.dqr + d.ddqr
    f_y = sp.lambdify(syms, d.Y1, "numpy")
    v_cols = [sp.diff(d.V, p) for p in d.phi]
    f_v = sp.lambdify(d.q, v_cols, "numpy")
    rows = []
    zero = [0.0] * d.n
    for _ in range(SAMPLES):
        q = rng.uniform(-np.pi, np.pi, d.n)
        rest = rng.uniform(-2.0, 2.0, 3 * d.n)
        rows.append(np.asarray(f_y(*q, *rest), float).reshape(d.n, len(d.phi)))
        rows.append((np.asarray(f_v(*q), float) - np.asarray(f_v(*zero), float)).reshape(1, -1))
    return np.vstack(rows)


def reduce_to_base(d: Derived, seed: int = 0) -> Derived:
    """The same dynamics over the base parameters (a new Derived); ``d.base`` says what each one is."""
    A = _columns(d, np.random.default_rng(seed))
    names = [str(p) for p in d.phi]
    scale = np.linalg.norm(A, axis=0)
    fixed = [j for j, nm in enumerate(names) if nm in d.time_varying or nm == KNOWN]
    candidates = [j for j in range(len(names)) if j not in fixed]
    kept: list[int] = []
    dropped: dict[int, np.ndarray] = {}
    for j in candidates:
        if scale[j] == 0.0:
            dropped[j] = np.zeros(0)
            continue
        if kept:
            beta, *_ = np.linalg.lstsq(A[:, kept], A[:, j], rcond=None)
            if np.linalg.norm(A[:, kept] @ beta - A[:, j]) <= RANK_TOL * scale[j]:
                dropped[j] = beta
                continue
        kept.append(j)
    # K: base = K @ full, one row per kept or fixed parameter, in the full set's order
    order = sorted(kept + fixed)
    K = np.zeros((len(order), len(names)))
    for r, j in enumerate(order):
        K[r, j] = 1.0
    for j, beta in dropped.items():
        for b, i in zip(beta, kept[:beta.size], strict=True):
            c = float(f"{b:.12g}")
            if abs(c) > 1e-12:
                K[order.index(i), j] = c
    base_syms, base, subs = [], {}, {}
    for r, j in enumerate(order):
        absorbed = [i for i in range(len(names)) if i != j and K[r, i] != 0.0]
        nm = names[j] + ("R" if absorbed else "")
        s = sp.Symbol(nm)
        base_syms.append(s)
        subs[d.phi[j]] = s
        terms = [names[j]] + [f"{_format(K[r, i])}*{names[i]}" for i in absorbed]
        base[nm] = " + ".join(terms).replace("+ -", "- ")
    for j in dropped:
        subs[d.phi[j]] = sp.Integer(0)
    notes = [f"{names[j]} does not appear in the dynamics" for j, b in dropped.items() if b.size == 0]
    if kept:
        for j in fixed:
            if names[j] == KNOWN:
                continue
            beta, *_ = np.linalg.lstsq(A[:, kept], A[:, j], rcond=None)
            if np.linalg.norm(A[:, kept] @ beta - A[:, j]) <= RANK_TOL * max(scale[j], 1e-300):
                notes.append(f"the column of the time-varying {names[j]} lies in the span of the constant parameters' columns "
                             "(kept as a parameter of its own: its rate enters through Y2)")
    idx = order
    out = Derived(n=d.n, q=d.q, dq=d.dq, dqr=d.dqr, ddqr=d.ddqr, x=d.x, phi=base_syms,
                  M=d.M.subs(subs), C=d.C.subs(subs), g=d.g.subs(subs), V=d.V.subs(subs),
                  Y1=d.Y1[:, idx], Y2=d.Y2[:, idx], time_varying=d.time_varying,
                  base=base, physical_names=d.physical_names, notes=tuple(notes))
    if d.B:
        out.phi0 = list(K @ np.asarray(d.phi0, float))
        out.B = (K @ np.asarray(d.B, float)).tolist()
    out.K = K
    return out
