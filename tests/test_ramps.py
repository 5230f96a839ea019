"""Smooth ramps and jumps in signals: values, exact derivatives, exact derivative bounds.

References: the derivatives are checked against central differences of the values (step 1e-5,
error ~ h^2 |f'''| / 6 plus eps |f| / h, below 1e-6 for the ramps drawn here); the bounds
against dense sampling (2e5 points over the ramps' span: the sampled max is below the bound by
at most the grid step times sup|f^(order+1)|, well under 1e-3 relative for durations >= 0.2 s).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tvadapt.scenarios._schema import Ramp, Signal
from tvadapt.scenarios._signals import AffineBank, SineBank


def bank(*signals):
    return SineBank(list(signals))


def test_single_ramp_values_and_closed_form_sups():
    c, D = 3.0, 2.0
    b = bank(Signal(offset=0.5, ramps=(Ramp(1.0, D, c),)))
    assert b.value(0.0)[0] == 0.5 and b.value(1.0)[0] == 0.5 and b.value(3.0)[0] == 3.5 and b.value(9.0)[0] == 3.5
    assert b.value(2.0)[0] == pytest.approx(0.5 + c / 2, rel=1e-15)  # S(1/2) = 1/2
    # sup|S'| = 15/8, sup|S''| = 10/sqrt(3), sup|S'''| = 60 (closed forms of the quintic smootherstep)
    assert b.derivative_bound(0)[0] == pytest.approx(3.5)
    assert b.derivative_bound(1)[0] == pytest.approx(15 / 8 * c / D, rel=1e-12)
    assert b.derivative_bound(2)[0] == pytest.approx(10 / math.sqrt(3) * c / D**2, rel=1e-12)
    assert b.derivative_bound(3)[0] == pytest.approx(60 * c / D**3, rel=1e-12)
    assert b.derivative_bound(4)[0] == math.inf  # S''' jumps at the ends


def test_ramp_is_twice_continuously_differentiable_at_its_ends():
    b = bank(Signal(ramps=(Ramp(1.0, 0.5, 2.0),)))
    for t0 in (1.0, 1.5):
        for order in (1, 2):
            left, right = b.derivative(t0 - 1e-9, order)[0], b.derivative(t0 + 1e-9, order)[0]
            assert abs(left - right) < 1e-6


def test_jump_changes_the_value_only():
    b = bank(Signal(offset=1.0, ramps=(Ramp(2.0, 0.0, -0.5),)))
    assert b.value(1.999)[0] == 1.0 and b.value(2.0)[0] == 0.5
    t = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(b.values(t, 1), 0.0)
    np.testing.assert_array_equal(b.values(t, 0)[:, 0], [1.0, 0.5, 0.5])
    assert b.derivative_bound(0)[0] == 1.0 and b.derivative_bound(1)[0] == 0.0 and b.derivative_bound(5)[0] == 0.0


# starts and durations on a 0.25 s grid: ramps either share an end exactly or are >= 0.25 s apart (a
# sliver of 1e-16 s where two ramps overlap has a true sup that no sampling can see)
quarter = st.integers(0, 20).map(lambda k: 0.25 * k)
ramps = st.lists(st.tuples(quarter, st.integers(1, 12).map(lambda k: 0.25 * k), st.floats(-3.0, 3.0)), min_size=1, max_size=4)


@settings(max_examples=40, deadline=None)
@given(ramps=ramps, offset=st.floats(-2.0, 2.0), order=st.integers(0, 3))
def test_bound_is_the_exact_sup_of_ramps(ramps, offset, order):
    sig = Signal(offset=offset, ramps=tuple(Ramp(s, d, c) for s, d, c in ramps))
    b = bank(sig)
    t = np.linspace(-1.0, 9.0, 200001)
    sampled = np.abs(b.values(t, order)[:, 0]).max()
    bound = b.derivative_bound(order)[0]
    assert sampled <= bound * (1 + 1e-9) + 1e-12
    assert sampled >= bound * (1 - 2e-3) - 1e-9


@settings(max_examples=30, deadline=None)
@given(ramps=ramps, amp=st.floats(0.0, 1.0), freq=st.floats(0.1, 2.0), order=st.integers(0, 2))
def test_derivatives_agree_with_differences_of_values_and_bound_covers_sines(ramps, amp, freq, order):
    sig = Signal(offset=0.3, amplitude=(amp,), frequency=(freq,), ramps=tuple(Ramp(s, d, c) for s, d, c in ramps))
    b = bank(sig)
    t = np.linspace(0.05, 8.0, 701)
    h = 1e-5
    # a central difference across a ramp's start or end, where the quintic's third derivative jumps, is no derivative:
    # the samples within h of one are left out (the grid hits t = 8.0, where a ramp from 5.0 lasting 3.0 ends)
    corners = np.array([x for s, d, _ in ramps for x in (s, s + d)])
    away = np.abs(t[:, None] - corners[None, :]).min(axis=1) > 2 * h
    fd = (b.values(t + h, order) - b.values(t - h, order)) / (2 * h)
    np.testing.assert_allclose(b.values(t, order + 1)[away], fd[away], atol=1e-4 * (1 + np.abs(fd[away]).max()))
    np.testing.assert_allclose(np.array([b.derivative(x, order + 1) for x in t]), b.values(t, order + 1), rtol=1e-12, atol=1e-12)
    dense = np.linspace(-1.0, 9.0, 100001)
    assert np.abs(b.values(dense, order)).max() <= b.derivative_bound(order)[0] * (1 + 1e-9) + 1e-12


def test_affine_bank_maps_physical_signals():
    p = bank(Signal(offset=0.5, ramps=(Ramp(1.0, 2.0, 3.0), Ramp(6.0, 1.5, -2.0))))
    A = AffineBank([1.0, 2.0, 0.0], [[0.0], [0.25], [1.0]], p)
    t = np.linspace(0, 10, 1001)
    np.testing.assert_allclose(A.values(t)[:, 2], p.values(t)[:, 0])
    np.testing.assert_allclose(A.values(t, 1)[:, 1], 0.25 * p.values(t, 1)[:, 0])
    np.testing.assert_allclose(A.value(2.0), [1.0, 2.0 + 0.25 * p.value(2.0)[0], p.value(2.0)[0]])
    np.testing.assert_allclose(A.derivative_bound(2), [0.0, 0.25 * p.derivative_bound(2)[0], p.derivative_bound(2)[0]])
    np.testing.assert_allclose(A.derivative_bound(0), [1.0, 2.0 + 0.25 * 3.5, 3.5])
