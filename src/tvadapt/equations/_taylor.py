"""Piecewise Taylor expansion of time-varying parameters.

On an interval ``[t0, t0 + T)`` each unknown parameter is written as

    f(t) = sum_{i<p} k_i (t - t0)^i + delta(t),        sup |f^(p)| <= c_p,

with p >= 1 coefficients ``k_0 .. k_{p-1}`` and a residue ``delta``.  By
Taylor's theorem with Lagrange remainder (Lemma 1 of the paper), with
``tau = t - t0``,

    |delta(t)|  <= c_p tau^p / p!            (5)/(9)
    |delta'(t)| <= c_p tau^(p-1) / (p-1)!    (7)

The hot functions (:func:`basis`, :func:`basis_integral`,
:func:`taylor_shift`) are plain loops over floats / float64 arrays with no
Python objects inside, so ``numba.njit`` can compile them unchanged.  The
remaining functions validate their arguments and are meant for set-up code.

The signal classes (:class:`Sines`, :class:`Polynomial`, :class:`SignalSum`)
describe parameters whose derivative bounds ``c_p`` are known analytically;
:func:`derivative_bound_numeric` estimates ``c_p`` for an arbitrary callable.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from numpy.polynomial import polynomial as _npoly

__all__ = [
    "basis",
    "basis_integral",
    "residue_bound",
    "residue_rate_bound",
    "taylor_shift",
    "Sines",
    "Polynomial",
    "SignalSum",
    "derivative_bound_numeric",
]


# ---------------------------------------------------------------------------
# Hot functions (numba-compatible: no validation, no Python objects)
# ---------------------------------------------------------------------------


def basis(tau, p, out=None):
    """Regressor basis ``[1, tau, ..., tau^(p-1)]`` of the expansion (5).

    ``tau = t - t0`` is the time since the start of the current interval.  If
    ``out`` (float64, length >= p) is given it is filled and returned.
    """
    return basis_into(tau, p, np.empty(p) if out is None else out)


def basis_into(tau, p, out):
    """:func:`basis` into ``out`` (float64, length >= p), returned."""
    v = 1.0
    for i in range(p):
        out[i] = v
        v *= tau
    return out


def basis_integral(tau_a, tau_b, p):
    """Exact integrals ``int_{tau_a}^{tau_b} tau^i dtau`` for ``i = 0..p-1``.

    Closed form ``(tau_b^(i+1) - tau_a^(i+1)) / (i + 1)``.  Multiplying the
    (zero-order-held) regressor by this vector integrates an estimator update
    of the form ``e(t) * basis(t - t0)`` exactly over one sample.
    """
    return basis_integral_into(tau_a, tau_b, p, np.empty(p))


def basis_integral_into(tau_a, tau_b, p, out):
    """:func:`basis_integral` into ``out`` (length >= p)."""
    pa = tau_a
    pb = tau_b
    for i in range(p):
        out[i] = (pb - pa) / (i + 1)
        pa *= tau_a
        pb *= tau_b
    return out


def taylor_shift(coeffs, dt):
    """Re-centre a polynomial in ``tau`` from ``t0`` to ``t0 + dt``.

    Returns ``c'`` with ``sum_i c'_i tau^i = sum_i c_i (tau + dt)^i``, i.e.

        c'_i = sum_{j >= i} C(j, i) c_j dt^(j - i).

    ``coeffs`` is a float64 array of shape ``(p,)`` or ``(p, m)``; each column
    of a 2-D array is shifted independently.  A new array is returned.
    """
    c = np.asarray(coeffs)
    return taylor_shift_into(c, dt, np.empty(c.shape))


def taylor_shift_into(c, dt, out):
    """:func:`taylor_shift` of the array ``c`` into ``out`` (same shape, not ``c``)."""
    p = c.shape[0]
    out.fill(0.0)
    for i in range(p):
        w = 1.0  # C(j, i) dt^(j - i), starting at j = i
        for j in range(i, p):
            out[i] += w * c[j]
            w *= dt * (j + 1) / (j + 1 - i)
    return out


# ---------------------------------------------------------------------------
# Argument validation helpers
# ---------------------------------------------------------------------------


def _check_order(value, name, minimum):
    """Return ``value`` as an int array, all integers >= ``minimum``."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "iu" or arr.size == 0 or np.any(arr < minimum):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return arr.astype(np.int64)


def _check_int(value, name, minimum):
    """Return ``value`` as a Python int >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_nonneg(value, name):
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr) & (arr >= 0.0)):
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    return arr


def _check_positive(value, name):
    if isinstance(value, bool) or not isinstance(value, Real) or not (
        math.isfinite(value) and value > 0.0
    ):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def _power_over_factorial(x, n):
    """``x^n / n!`` as a running product (no overflow of ``n!``)."""
    r = 1.0
    for k in range(1, int(n) + 1):
        r *= x / k
    return r


_pof = np.vectorize(_power_over_factorial, otypes=[float])


def _scalar_or_array(out):
    return out[()] if out.ndim == 0 else out


# ---------------------------------------------------------------------------
# Residue bounds
# ---------------------------------------------------------------------------


def residue_bound(c, T, p):
    """Bound on the Taylor residue, eq. (5)/(9): ``|delta| <= c T^p / p!``.

    ``c`` bounds ``|f^(p)|``, ``T`` is the interval length (or any elapsed
    ``tau = t - t0 <= T`` for the pointwise bound) and ``p >= 1`` the number of
    Taylor coefficients.  Broadcasts elementwise over array ``c``, ``T``, ``p``.
    """
    c = _check_nonneg(c, "c")
    T = _check_nonneg(T, "T")
    p = _check_order(p, "p", 1)
    return _scalar_or_array(np.asarray(c * _pof(T, p)))


def residue_rate_bound(c, T, p):
    """Bound on the residue's derivative, eq. (7): ``|delta'| <= c T^(p-1)/(p-1)!``.

    For ``p = 1`` this is ``c`` itself.  Arguments as in :func:`residue_bound`.
    """
    c = _check_nonneg(c, "c")
    T = _check_nonneg(T, "T")
    p = _check_order(p, "p", 1)
    return _scalar_or_array(np.asarray(c * _pof(T, p - 1)))


# ---------------------------------------------------------------------------
# Signals with known derivative bounds
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Sines:
    """``f(t) = offset + sum_k A_k sin(2 pi f_k t + phi_k)``.

    ``frequency`` is in Hz, ``phase`` in rad; ``amplitude``, ``frequency`` and
    ``phase`` are tuples of equal length (``phase`` may be empty for all-zero
    phases).
    """

    offset: float = 0.0
    amplitude: tuple = ()
    frequency: tuple = ()
    phase: tuple = ()

    def __post_init__(self):
        amp = tuple(float(a) for a in np.atleast_1d(self.amplitude))
        freq = tuple(float(f) for f in np.atleast_1d(self.frequency))
        phase = tuple(float(f) for f in np.atleast_1d(self.phase))
        if len(phase) == 0:
            phase = (0.0,) * len(amp)
        if not (len(amp) == len(freq) == len(phase)):
            raise ValueError(
                "amplitude, frequency and phase must have equal lengths, got "
                f"{len(amp)}, {len(freq)}, {len(phase)}"
            )
        if not all(math.isfinite(f) and f >= 0.0 for f in freq):
            raise ValueError(f"frequency must be finite and >= 0 [Hz], got {freq!r}")
        if not all(math.isfinite(v) for v in amp + phase + (float(self.offset),)):
            raise ValueError("offset, amplitude and phase must be finite")
        object.__setattr__(self, "offset", float(self.offset))
        object.__setattr__(self, "amplitude", amp)
        object.__setattr__(self, "frequency", freq)
        object.__setattr__(self, "phase", phase)

    def value(self, t):
        """``f(t)``, vectorised over ``t``."""
        return self.derivative(t, 0)

    def derivative(self, t, order):
        """``f^(order)(t)`` = ``sum_k A_k w_k^n sin(w_k t + phi_k + n pi/2)``."""
        n = _check_int(order, "order", 0)
        t = np.asarray(t, dtype=float)
        out = np.full(t.shape, self.offset if n == 0 else 0.0)
        for a, f, ph in zip(self.amplitude, self.frequency, self.phase, strict=True):
            w = 2.0 * math.pi * f
            out = out + a * w**n * np.sin(w * t + ph + n * math.pi / 2.0)
        return _scalar_or_array(out)

    def derivative_bound(self, order, horizon=None):
        """``sum_k |A_k| (2 pi f_k)^order`` (plus ``|offset|`` for order 0).

        This is the exact ``sup_t |f^(order)(t)|`` over all t for a single
        sinusoid and for rationally independent frequencies (by Kronecker's
        theorem the phases come arbitrarily close to aligning); otherwise
        (commensurate frequencies) it is a valid, possibly conservative,
        upper bound.  ``horizon`` is accepted for interface uniformity and
        ignored (the bound holds on any horizon).
        """
        n = _check_int(order, "order", 0)
        b = sum(abs(a) * (2.0 * math.pi * f) ** n for a, f in zip(self.amplitude, self.frequency, strict=True))
        return float(b + (abs(self.offset) if n == 0 else 0.0))


@dataclass(frozen=True)
class Polynomial:
    """``f(t) = sum_i c_i t^i`` (``coeffs`` in increasing powers)."""

    coeffs: tuple = (0.0,)

    def __post_init__(self):
        c = tuple(float(v) for v in np.atleast_1d(self.coeffs))
        if len(c) == 0 or not all(math.isfinite(v) for v in c):
            raise ValueError(f"coeffs must be a non-empty sequence of finite numbers, got {c!r}")
        object.__setattr__(self, "coeffs", c)

    def _der(self, n):
        return _npoly.polytrim(_npoly.polyder(np.array(self.coeffs), n)) if n else np.array(self.coeffs)

    def value(self, t):
        """``f(t)``, vectorised over ``t``."""
        return self.derivative(t, 0)

    def derivative(self, t, order):
        """``f^(order)(t)``, vectorised over ``t``."""
        n = _check_int(order, "order", 0)
        d = self._der(n)
        return _scalar_or_array(np.asarray(_npoly.polyval(np.asarray(t, dtype=float), d) * 1.0))

    def derivative_bound(self, order, horizon=None):
        """Exact ``max_{t in [0, horizon]} |f^(order)(t)|``.

        ``horizon`` may be omitted when the derivative is constant.  Otherwise
        the maximum is taken over the endpoints and the real parts of the
        roots of the next derivative clipped to the interval (extra candidate
        points inside the interval never raise the maximum, so near-real
        roots need no classification).
        """
        n = _check_int(order, "order", 0)
        d = _npoly.polytrim(self._der(n))
        if len(d) == 1:
            return float(abs(d[0]))
        if horizon is None:
            raise ValueError(
                f"horizon is required for the bound of a non-constant derivative (order {n})"
            )
        H = _check_positive(horizon, "horizon")
        roots = _npoly.polyroots(_npoly.polyder(d)) if len(d) > 2 else np.empty(0)
        cand = np.concatenate(([0.0, H], np.clip(np.real(roots), 0.0, H)))
        return float(np.max(np.abs(_npoly.polyval(cand, d))))


@dataclass(frozen=True)
class SignalSum:
    """Sum of signals (``Sines``, ``Polynomial``, nested ``SignalSum``)."""

    terms: tuple = ()

    def __post_init__(self):
        terms = tuple(self.terms)
        if len(terms) == 0:
            raise ValueError("terms must contain at least one signal")
        for s in terms:
            if not all(hasattr(s, m) for m in ("value", "derivative", "derivative_bound")):
                raise ValueError(
                    "terms must have value, derivative and derivative_bound methods, "
                    f"got {type(s).__name__}"
                )
        object.__setattr__(self, "terms", terms)

    def value(self, t):
        """``f(t)``, vectorised over ``t``."""
        return self.derivative(t, 0)

    def derivative(self, t, order):
        """``f^(order)(t)`` = sum of the terms' derivatives."""
        return _scalar_or_array(np.asarray(sum(s.derivative(t, order) for s in self.terms)))

    def derivative_bound(self, order, horizon=None):
        """Sum of the terms' bounds: a valid upper bound (triangle inequality)."""
        return float(sum(s.derivative_bound(order, horizon) for s in self.terms))


def derivative_bound_numeric(
    f: Callable, order: int, horizon: float, n: int = 20001, safety: float = 1.0
) -> float:
    """Estimate ``sup_{t in [0, horizon]} |f^(order)(t)|`` from samples.

    ``f`` is sampled on the uniform grid ``t_k = k h``, ``h = horizon/(n-1)``
    (vectorised call if ``f`` accepts arrays, else point by point) and the
    ``order``-th forward difference ``Delta^order f / h^order`` is taken; it
    equals ``f^(order)`` at an intermediate point, so it approximates the
    derivative on ``[t_k, t_k + order h]`` with ``O(h)`` error (``O(h^2)`` at
    the midpoint).  Step choice: ``h`` must resolve the fastest variation of
    ``f`` (say >= 20 samples per period), but round-off grows like
    ``2^order * eps * max|f| / h^order``, so for high orders do not make
    ``n`` huge.  The result is an *estimate* (sampling tends to
    underestimate a sup); it is multiplied by ``safety`` (default 1.0) which
    the caller may set > 1 for a margin.
    """
    order = _check_int(order, "order", 0)
    horizon = _check_positive(horizon, "horizon")
    n = _check_int(n, "n", order + 2)
    safety = _check_positive(safety, "safety")
    t = np.linspace(0.0, horizon, n)
    try:
        v = np.asarray(f(t), dtype=float)
        if v.shape != t.shape:
            raise ValueError
    except (TypeError, ValueError):
        v = np.array([float(f(tk)) for tk in t])
    h = t[1] - t[0]
    d = np.diff(v, n=order) / h**order if order else v
    return float(safety * np.max(np.abs(d)))
