"""Tests for tvadapt.equations._taylor: residue bounds (5)/(7)/(9), Lemma 1, basis,
Taylor shift and derivative bounds of known signals."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from tvadapt.equations._taylor import (
    Polynomial,
    SignalSum,
    Sines,
    basis,
    basis_integral,
    derivative_bound_numeric,
    residue_bound,
    residue_rate_bound,
    taylor_shift,
)

# Relative tolerance for closed-form comparisons: the functions do a handful of
# float64 operations, so agreement to ~1e-14 relative is expected.
RTOL = 1e-13

C_I = 1.5 * (4 * math.pi) ** 2
C_D = 120 * (3 * math.pi) ** 2
T = 0.004


# --------------------------------------------------------------- residue bounds


def test_residue_bounds_hand_computed():
    pi2 = math.pi * math.pi
    assert residue_bound(C_I, T, 2) == pytest.approx(1.5 * 16 * pi2 * 0.004 * 0.004 / 2, rel=RTOL)
    assert residue_rate_bound(C_I, T, 2) == pytest.approx(1.5 * 16 * pi2 * 0.004, rel=RTOL)
    assert residue_bound(C_D, T, 2) == pytest.approx(120 * 9 * pi2 * 0.004 * 0.004 / 2, rel=RTOL)


def test_residue_bounds_three_significant_digits():
    # The paper quotes 3 significant digits; compare after rounding to 3.
    def sig3(x):
        return float(f"{x:.3g}")

    assert sig3(residue_bound(C_I, T, 2)) == 0.00189
    assert sig3(residue_rate_bound(C_I, T, 2)) == 0.947
    assert sig3(residue_bound(C_D, T, 2)) == 0.0853


def test_residue_bounds_small_orders_and_broadcasting():
    assert residue_bound(3.0, 0.5, 1) == pytest.approx(1.5, rel=RTOL)
    assert residue_rate_bound(3.0, 0.5, 1) == pytest.approx(3.0, rel=RTOL)  # (7) with p = 1
    assert residue_bound(6.0, 0.5, 3) == pytest.approx(6.0 * 0.125 / 6.0, rel=RTOL)
    got = residue_bound(np.array([1.0, 2.0]), 0.1, np.array([1, 3]))
    np.testing.assert_allclose(got, [0.1, 2.0 * 1e-3 / 6.0], rtol=RTOL)
    got = residue_rate_bound(np.array([[1.0], [2.0]]), 0.1, np.array([1, 2, 3]))
    assert got.shape == (2, 3)
    np.testing.assert_allclose(got[1], [2.0, 0.2, 2.0 * 0.01 / 2.0], rtol=RTOL)
    # Large p must not overflow p! (running product).
    assert residue_bound(1.0, 1.0, 200) == pytest.approx(math.exp(-math.lgamma(201.0)), rel=1e-10)


@settings(max_examples=200, deadline=None)
@given(
    t0=st.floats(-20.0, 20.0),
    length=st.floats(1e-3, 3.0),
    frac=st.floats(0.0, 1.0),
    p=st.integers(1, 8),
)
def test_lemma1_sine_remainder(t0, length, frac, p):
    """For f = sin (|f^(p)| <= 1) the Taylor remainder obeys (5)/(9) and (7)."""
    tau = frac * length
    d = [math.sin(t0 + i * math.pi / 2) for i in range(p + 1)]  # f^(i)(t0)
    taylor = sum(d[i] * tau**i / math.factorial(i) for i in range(p))
    taylor_rate = sum(d[i] * tau ** (i - 1) / math.factorial(i - 1) for i in range(1, p))
    delta = math.sin(t0 + tau) - taylor
    delta_rate = math.cos(t0 + tau) - taylor_rate
    # Absolute slack 1e-12: round-off of sin and of the Taylor sum (terms <= e^3).
    assert abs(delta) <= residue_bound(1.0, tau, p) + 1e-12
    assert abs(delta) <= residue_bound(1.0, length, p) + 1e-12
    assert abs(delta_rate) <= residue_rate_bound(1.0, tau, p) + 1e-12


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: residue_bound(1.0, 0.1, 0), r"p must be an integer >= 1, got 0"),
        (lambda: residue_bound(1.0, 0.1, 1.5), r"p must be an integer >= 1"),
        (lambda: residue_rate_bound(1.0, 0.1, np.array([1, 0])), r"p must be an integer >= 1"),
        (lambda: residue_bound(-1.0, 0.1, 2), r"c must be finite and >= 0"),
        (lambda: residue_rate_bound(1.0, -0.1, 2), r"T must be finite and >= 0"),
        (lambda: Sines(amplitude=(1.0, 2.0), frequency=(1.0,)), r"equal lengths"),
        (lambda: Sines(amplitude=(1.0,), frequency=(-1.0,)), r"frequency must be finite and >= 0"),
        (lambda: Sines(amplitude=(1.0,), frequency=(1.0,)).derivative_bound(-1), r"order must be an integer >= 0"),
        (lambda: Polynomial(coeffs=()), r"coeffs must be a non-empty"),
        (lambda: Polynomial(coeffs=(1.0, 2.0, 3.0)).derivative_bound(1), r"horizon is required"),
        (lambda: Polynomial(coeffs=(1.0, 2.0, 3.0)).derivative_bound(1, horizon=0.0), r"horizon must be a finite number > 0"),
        (lambda: SignalSum(terms=()), r"terms must contain at least one signal"),
        (lambda: SignalSum(terms=(1.0,)), r"terms must have value, derivative"),
        (lambda: derivative_bound_numeric(np.sin, 2, 1.0, n=3), r"n must be an integer >= 4"),
        (lambda: derivative_bound_numeric(np.sin, 1, 1.0, safety=0.0), r"safety must be a finite number > 0"),
        (lambda: derivative_bound_numeric(np.sin, 1, -1.0), r"horizon must be a finite number > 0"),
    ],
)
def test_error_messages(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# ------------------------------------------------------------------- basis


def test_basis_values_and_out():
    np.testing.assert_array_equal(basis(0.5, 4), [1.0, 0.5, 0.25, 0.125])
    out = np.zeros(3)
    assert basis(2.0, 3, out) is out
    np.testing.assert_array_equal(out, [1.0, 2.0, 4.0])
    np.testing.assert_array_equal(basis(0.0, 3), [1.0, 0.0, 0.0])


def test_basis_integral_vs_quad():
    rng = np.random.default_rng(1)
    for _ in range(20):
        a, b = np.sort(rng.uniform(-1.0, 2.0, 2))
        p = int(rng.integers(1, 7))
        exact = [quad(lambda t, i=i: t**i, a, b, epsabs=1e-14, epsrel=1e-13)[0] for i in range(p)]
        # quad is accurate to ~1e-13 on smooth monomials; reversed limits negate.
        np.testing.assert_allclose(basis_integral(a, b, p), exact, rtol=1e-11, atol=1e-13)
        np.testing.assert_allclose(basis_integral(b, a, p), -np.array(exact), rtol=1e-11, atol=1e-13)


def test_basis_integral_over_zoh_sample_matches_basis_midpoint_for_p1_p2():
    # For p <= 2 the integrand is at most linear: the midpoint rule is exact.
    a, b = 0.3, 0.35
    np.testing.assert_allclose(basis_integral(a, b, 2), (b - a) * basis(0.5 * (a + b), 2), rtol=1e-13)


# ------------------------------------------------------------ taylor_shift

coeff_lists = st.lists(st.floats(-10.0, 10.0), min_size=1, max_size=8)


@settings(max_examples=200, deadline=None)
@given(c=coeff_lists, dt=st.floats(-2.0, 2.0), tau=st.floats(-2.0, 2.0))
def test_taylor_shift_value_identity(c, dt, tau):
    c = np.array(c)
    shifted = taylor_shift(c, dt)
    lhs = np.polynomial.polynomial.polyval(tau, shifted)
    rhs = np.polynomial.polynomial.polyval(tau + dt, c)
    # Terms are up to 10 * 4^7 ~ 2e5 in size; allow 1e-12 relative to that scale.
    scale = np.sum(np.abs(c) * 4.0 ** np.arange(c.size)) + 1.0
    assert abs(lhs - rhs) <= 1e-12 * scale


@settings(max_examples=200, deadline=None)
@given(c=coeff_lists, dt=st.floats(-1.0, 1.0))
def test_taylor_shift_roundtrip(c, dt):
    c = np.array(c)
    back = taylor_shift(taylor_shift(c, dt), -dt)
    # Binomial weights up to C(7,3) 2^7 ~ 4e3 amplify round-off; 1e-11 relative.
    np.testing.assert_allclose(back, c, atol=1e-11 * (np.max(np.abs(c)) + 1.0))


def test_taylor_shift_columns_and_exact_small_case():
    np.testing.assert_allclose(taylor_shift(np.array([1.0, 2.0, 3.0]), 0.5), [2.75, 5.0, 3.0], rtol=RTOL)
    rng = np.random.default_rng(2)
    c = rng.normal(size=(4, 3))
    s = taylor_shift(c, 0.7)
    assert s.shape == (4, 3)
    for k in range(3):
        np.testing.assert_allclose(s[:, k], taylor_shift(c[:, k].copy(), 0.7), rtol=RTOL)
    np.testing.assert_array_equal(taylor_shift(c, 0.0), c)


# -------------------------------------------------------- derivative bounds


def test_single_sinusoid_exact():
    s = Sines(offset=0.0, amplitude=(1.5,), frequency=(2.0,), phase=(0.3,))
    for n in range(5):
        assert s.derivative_bound(n) == pytest.approx(1.5 * (4 * math.pi) ** n, rel=RTOL)
    t = np.linspace(0.0, 1.0, 200001)  # 4e5 samples over 2 periods: sampled max within 1e-8
    for n in range(4):
        sampled = np.max(np.abs(s.derivative(t, n)))
        assert sampled <= s.derivative_bound(n) * (1 + 1e-12)
        assert sampled >= s.derivative_bound(n) * (1 - 1e-8)
    assert Sines(offset=-2.0, amplitude=(1.0,), frequency=(1.0,)).derivative_bound(0) == 3.0


def test_sines_derivative_matches_finite_difference():
    s = Sines(offset=0.5, amplitude=(1.0, 0.3), frequency=(1.0, 3.7), phase=(0.2, -1.0))
    t = np.linspace(0.0, 2.0, 101)
    h = 1e-5
    fd = (s.value(t + h) - s.value(t - h)) / (2 * h)
    # Central difference error ~ h^2 |f'''| / 6 ~ 1e-10 * 1e4; round-off ~ 1e-16 / h.
    np.testing.assert_allclose(s.derivative(t, 1), fd, atol=1e-5)
    w1, w2 = 2 * np.pi, 2 * np.pi * 3.7
    closed = -(w1**2) * np.sin(w1 * t + 0.2) - 0.3 * w2**2 * np.sin(w2 * t - 1.0)
    np.testing.assert_allclose(s.derivative(t, 2), closed, rtol=1e-12, atol=1e-10)
    assert np.ndim(s.value(0.1)) == 0


def test_incommensurate_sum_bound_is_tight():
    s = Sines(offset=0.3, amplitude=(1.0, 0.5), frequency=(1.0, math.sqrt(2.0)), phase=(0.2, 1.0))
    t = np.linspace(0.0, 1000.0, 2_000_001)
    for n in range(3):
        sampled = np.max(np.abs(s.derivative(t, n)))
        bound = s.derivative_bound(n)
        assert sampled <= bound * (1 + 1e-12)
        # Over 1000 s phases align to within ~1e-3 rad: sampled max >= 99.9 %.
        assert sampled >= 0.999 * bound


def test_polynomial_exact_vs_dense_grid():
    p = Polynomial(coeffs=(1.0, -3.0, 0.0, 2.0))  # 1 - 3t + 2t^3
    assert p.derivative_bound(0, horizon=2.0) == pytest.approx(11.0, rel=RTOL)
    assert p.derivative_bound(0, horizon=1.0) == pytest.approx(1.0, rel=RTOL)
    assert p.derivative_bound(1, horizon=1.0) == pytest.approx(3.0, rel=RTOL)
    assert p.derivative_bound(3) == 12.0 and p.derivative_bound(5) == 0.0
    rng = np.random.default_rng(3)
    for _ in range(20):
        poly = Polynomial(coeffs=tuple(rng.normal(size=int(rng.integers(2, 7)))))
        H = float(rng.uniform(0.5, 3.0))
        t = np.linspace(0.0, H, 100001)
        for n in range(3):
            bound = poly.derivative_bound(n, horizon=H)
            sampled = np.max(np.abs(poly.derivative(t, n)))
            # Grid step 3e-5: the sampled max is within ~1e-8 relative of the
            # true max near an interior extremum (quadratic there).
            assert sampled <= bound * (1 + 1e-10) + 1e-12
            assert sampled >= bound * (1 - 1e-6) - 1e-12


def test_signal_sum_bound_and_value():
    a = Sines(amplitude=(1.0,), frequency=(0.5,))
    b = Polynomial(coeffs=(0.0, 1.0, 0.5))
    s = SignalSum(terms=(a, b))
    t = np.linspace(0.0, 2.0, 11)
    np.testing.assert_allclose(s.value(t), a.value(t) + b.value(t), rtol=RTOL)
    assert s.derivative_bound(1, horizon=2.0) == pytest.approx(math.pi + 3.0, rel=RTOL)
    assert s.derivative_bound(2) == pytest.approx(math.pi**2 + 1.0, rel=RTOL)


def test_derivative_bound_numeric():
    # sin on [0, 10]: sup of every derivative is 1 (attained in range).
    for n in range(4):
        est = derivative_bound_numeric(np.sin, n, 10.0, n=20001)
        # h = 5e-4: difference error O(h) ~ 1e-3 at worst, round-off 2^n 1e-16/h^n.
        assert est == pytest.approx(1.0, abs=2e-3)
    # Scalar-only callable falls back to point evaluation; safety scales.
    est = derivative_bound_numeric(lambda t: math.cos(2.0 * t), 1, 5.0, n=5001, safety=1.5)
    assert est == pytest.approx(3.0, rel=2e-3)
