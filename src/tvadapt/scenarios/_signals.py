"""A vector of signals, evaluated fast: ``f_a(t) = offset_a + sum_k A_ak sin(w_ak t + ph_ak) + ramps_a(t)``.

Used for the plant's true parameters phi(t), its disturbance d(t) and the desired trajectory
q_d(t). The sines' derivative bound comes from :class:`tvadapt.equations._taylor.Sines`.

Ramps: ``change * S((t - start)/duration)`` with the quintic smootherstep
``S(x) = 10x^3 - 15x^4 + 6x^5`` on [0, 1], whose first and second derivatives vanish at both
ends, so a ramped signal is C^2 (its third derivative jumps at the ends, by 60 change/D^3; its
fourth does not exist there). Per ramp: sup|S'| = 15/8 at x = 1/2; sup|S''| = 10/sqrt(3) at
x = 1/2 -+ sqrt(3)/6; sup|S'''| = 60 at the ends. A ramp of duration 0 is a jump: the value
changes at ``start`` (for ``t >= start``) and the derivatives exclude the impulse (the shared
signal interface: the payload leaves with the link's velocity, no impulse).

``derivative_bound(order)`` is the exact ``sup_t |f^(order)|`` of the ramps and offset (the
function is a polynomial between the ramps' ends, so the sup is at a piece's end or at a root
of the next derivative), plus the sines' bound: exact when a component has only ramps or only
sines, an upper bound when it has both. For order >= 4 with a ramp of positive duration the
derivative does not exist at the ramp's ends: the bound is inf.

Expressions: a component may also carry an expression in t (``Signal.expression``, parsed by
:mod:`tvadapt.scenarios._expr`, never evaluated as code), added to its sines and ramps; its derivatives are
symbolic and its bound is rigorous over ``[0, horizon]`` (the run), so ``derivative_bound`` takes
the horizon (default: the bank's). Alone, an expression's bound is its sup within
``tvadapt.scenarios._expr.RTOL``; with sines or ramps the bounds add (triangle inequality).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import Polynomial

from .._errors import ScenarioError
from ..equations._taylor import Sines
from ._expr import compile_expression
from ._schema import Signal

# S(x) = 10x^3 - 15x^4 + 6x^5 and its derivatives, increasing powers of x
_S = Polynomial([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])
_S_DER = [_S.deriv(k) if k else _S for k in range(6)]


_S_COEF = [tuple(float(c) for c in P.coef) for P in _S_DER]  # increasing powers, for Horner


def _horner(coef, x):
    v = coef[-1]
    for c in coef[-2::-1]:
        v = v * x + c
    return v


def _ramp_part(t, start, dur, change, order):
    """Sum over ramps of ``change * d^order/dt^order S((t - start)/dur)``; ramps have shape (n, kr), ``t`` broadcasts."""
    jump = dur == 0.0
    D = np.where(jump, 1.0, dur)
    x = (t - start) / D
    if order == 0:
        v = np.where(jump, (x >= 0.0).astype(float), _horner(_S_COEF[0], np.clip(x, 0.0, 1.0)))
        return (change * v).sum(axis=-1)
    if order >= len(_S_DER):
        return (change * 0.0 * x).sum(axis=-1)
    inside = (x > 0.0) & (x < 1.0) & ~jump
    v = np.where(inside, _horner(_S_COEF[order], np.where(inside, x, 0.0)) / D**order, 0.0)
    return (change * v).sum(axis=-1)


def _ramp_scalar(t: float, ramps, order: int, n: int) -> np.ndarray:
    """The same at one time, in plain float arithmetic (the loop calls this at every RK4 stage)."""
    out = np.zeros(n)
    for a, s0, D, c in ramps:
        if D == 0.0:
            if order == 0 and t >= s0:
                out[a] += c
            continue
        x = (t - s0) / D
        if order == 0:
            out[a] += c * (1.0 if x >= 1.0 else (_horner(_S_COEF[0], x) if x > 0.0 else 0.0))
        elif 0.0 < x < 1.0 and order < len(_S_COEF):
            out[a] += c * _horner(_S_COEF[order], x) / D**order
    return out


class SineBank:
    def __init__(self, signals: tuple[Signal, ...] | list[Signal], horizon: float | None = None):
        self.signals = tuple(signals)
        self.horizon = horizon  # [0, horizon]: where the bounds of expression components hold
        self.exprs = [compile_expression(s.expression) if getattr(s, "expression", "") else None for s in self.signals]
        k = max([len(s.amplitude) for s in self.signals] + [1])
        n = len(self.signals)
        self.offset = np.zeros(n)
        self.A = np.zeros((n, k))
        self.w = np.zeros((n, k))
        self.ph = np.zeros((n, k))
        for a, s in enumerate(self.signals):
            self.offset[a] = s.offset
            for j, amp in enumerate(s.amplitude):
                self.A[a, j] = amp
                self.w[a, j] = 2.0 * math.pi * s.frequency[j]
                self.ph[a, j] = s.phase[j] if s.phase else 0.0
        kr = max([len(s.ramps) for s in self.signals] + [0])
        self.r_start = np.zeros((n, kr))
        self.r_dur = np.zeros((n, kr))
        self.r_change = np.zeros((n, kr))
        for a, s in enumerate(self.signals):
            for j, r in enumerate(s.ramps):
                self.r_start[a, j], self.r_dur[a, j], self.r_change[a, j] = r.start, r.duration, r.change
        self.has_ramps = bool(np.any(self.r_change))
        self._ramps = [(a, r.start, r.duration, r.change) for a, s in enumerate(self.signals) for r in s.ramps if r.change != 0.0]
        self.constant = not np.any(self.A * self.w) and not self.has_ramps and not any(self.exprs)

    def __len__(self) -> int:
        return len(self.signals)

    def value(self, t: float) -> np.ndarray:
        if self.constant:
            return self.offset.copy()
        v = self.offset + (self.A * np.sin(self.w * t + self.ph)).sum(axis=1)
        if self.has_ramps:
            v = v + _ramp_scalar(float(t), self._ramps, 0, len(self.signals))
        return self._add_exprs(v, t, 0)

    def derivative(self, t: float, order: int) -> np.ndarray:
        if order == 0:
            return self.value(t)
        if self.constant:
            return np.zeros_like(self.offset)
        v = (self.A * self.w**order * np.sin(self.w * t + self.ph + order * math.pi / 2)).sum(axis=1)
        if self.has_ramps:
            v = v + _ramp_scalar(float(t), self._ramps, order, len(self.signals))
        return self._add_exprs(v, t, order)

    def values(self, t: np.ndarray, order: int = 0) -> np.ndarray:
        """All components at many times: shape (len(t), n)."""
        t = np.asarray(t, float)[:, None, None]
        v = (self.A * self.w**order * np.sin(self.w * t + self.ph + order * math.pi / 2)).sum(axis=2)
        if self.has_ramps:
            v = v + _ramp_part(t, self.r_start, self.r_dur, self.r_change, order)
        v = v + (self.offset if order == 0 else 0.0)
        for a, ex in enumerate(self.exprs):
            if ex is not None:
                v[:, a] += ex.values(t[:, 0, 0], order)
        return v

    def _add_exprs(self, v: np.ndarray, t: float, order: int) -> np.ndarray:
        for a, ex in enumerate(self.exprs):
            if ex is not None:
                v[a] += ex.derivative(t, order)
        return v

    def sines(self, a: int) -> Sines:
        s = self.signals[a]
        return Sines(offset=s.offset, amplitude=tuple(s.amplitude), frequency=tuple(s.frequency),
                     phase=tuple(s.phase) if s.phase else tuple(0.0 for _ in s.amplitude))

    def derivative_bound(self, order: int, horizon: float | None = None) -> np.ndarray:
        """sup_t |f_a^(order)| per component (exact for one sinusoid, for ramps alone, or for an
        expression alone over [0, horizon]; see the module docstring)."""
        out = np.zeros(len(self))
        for a in range(len(self)):
            s = self.signals[a]
            sines = Sines(offset=0.0, amplitude=tuple(s.amplitude), frequency=tuple(s.frequency))
            ex = self.exprs[a]
            if ex is not None and order == 0 and not s.amplitude and not np.any(self.r_change[a]):
                out[a] = ex.shifted_bound(self.offset[a], self._horizon(ex, horizon))
                continue
            out[a] = sines.derivative_bound(order) + ramp_sup(self.offset[a], self.r_start[a], self.r_dur[a],
                                                              self.r_change[a], order)
            if ex is not None:
                out[a] += ex.derivative_bound(order, self._horizon(ex, horizon))
        return out

    def _horizon(self, ex, horizon):
        h = horizon if horizon is not None else self.horizon
        if h is None:
            raise ScenarioError(f"expression {ex.text!r}: its derivative bound needs a horizon (the run's duration)")
        return h


def ramp_sup(offset: float, start, dur, change, order: int) -> float:
    """Exact ``sup_t |d^order/dt^order (offset + sum of ramps)|`` (jumps count in the value only)."""
    start, dur, change = (np.asarray(v, float) for v in (start, dur, change))
    keep = change != 0.0
    start, dur, change = start[keep], dur[keep], change[keep]
    if start.size == 0 or (order >= 1 and not np.any(dur > 0)):
        return abs(offset) if order == 0 else 0.0
    if order >= 4:
        return math.inf
    cuts = np.unique(np.concatenate([start, start + dur]))
    lows = np.concatenate([[cuts[0] - 1.0], cuts])
    highs = np.concatenate([cuts, [cuts[-1] + 1.0]])
    best = 0.0
    for a, b in zip(lows, highs, strict=True):
        mid = 0.5 * (a + b)
        P = Polynomial([offset if order == 0 else 0.0])
        for s0, D, c in zip(start, dur, change, strict=True):
            if D == 0.0 or mid >= s0 + D:
                if order == 0 and mid >= s0:
                    P = P + c
            elif mid > s0:  # d^order/dt^order of c S((t - s0)/D), a polynomial in t on this piece
                # in the local variable u = t - mid: well-conditioned coefficients, so the roots
                # of P' (the candidate extrema) come out to round-off, not to ~1e-4 as in t
                P = P + c * _S_DER[order](Polynomial([(mid - s0) / D, 1.0 / D])) / D**order
        cand = [a - mid, b - mid]
        if P.degree() >= 2:
            cand += [float(r.real) for r in P.deriv().roots() if abs(r.imag) < 1e-9 * (1 + abs(r)) and a - mid <= r.real <= b - mid]  # type: ignore[operator]  # numpy's complex roots
        best = max(best, float(np.max(np.abs(P(np.asarray(cand))))))
    return best


class AffineBank:
    """``phi(t) = phi0 + B p(t)``: a model's parameters from named physical signals ``p`` (a SineBank).

    The SineBank interface (value, derivative, values, derivative_bound), so the loop tabulates it
    the same way. ``derivative_bound`` is ``|B| @ bound(p)`` for order >= 1 and
    ``|phi0| + |B| @ bound(p)`` for order 0: exact when each parameter depends on at most one
    physical quantity (the filling arm's do), an upper bound otherwise.
    """

    signals = None  # no per-parameter Signal; callers that need one are given the numbers instead

    def __init__(self, phi0, B, physical: SineBank):
        self.phi0 = np.asarray(phi0, float)
        self.B = np.asarray(B, float).reshape(self.phi0.shape[0], len(physical))
        self.physical = physical
        self.constant = physical.constant

    def __len__(self) -> int:
        return self.phi0.shape[0]

    def value(self, t: float) -> np.ndarray:
        return self.phi0 + self.B @ self.physical.value(t)

    def derivative(self, t: float, order: int) -> np.ndarray:
        if order == 0:
            return self.value(t)
        return self.B @ self.physical.derivative(t, order)

    def values(self, t: np.ndarray, order: int = 0) -> np.ndarray:
        v = self.physical.values(t, order) @ self.B.T
        return v + (self.phi0 if order == 0 else 0.0)

    def derivative_bound(self, order: int, horizon: float | None = None) -> np.ndarray:
        if order == 0:
            return self.bound_of_values(horizon)
        return np.abs(self.B) @ self.physical.derivative_bound(order, horizon)

    def bound_of_values(self, horizon: float | None = None) -> np.ndarray:
        """sup |phi0 + B p|: exact for one ramped physical quantity per parameter (phi_j is then offset plus ramps)."""
        out = np.abs(self.phi0) + np.abs(self.B) @ self.physical.derivative_bound(0, horizon)
        P = self.physical
        for j in range(len(self)):
            nz = np.flatnonzero(self.B[j])
            if nz.size == 1 and not P.signals[nz[0]].amplitude and P.exprs[nz[0]] is None:
                k, b = nz[0], self.B[j, nz[0]]
                out[j] = ramp_sup(self.phi0[j] + b * P.offset[k], P.r_start[k], P.r_dur[k], b * P.r_change[k], 0)
        return out
