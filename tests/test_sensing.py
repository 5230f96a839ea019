"""Sampled-data realism: quantisation, velocity estimation, delay and saturation in the loop."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import tvadapt
from conftest import shortened
from tvadapt.engine._sensing import lowpass_coefficient, quantise, saturate, velocity_estimate
from tvadapt.scenarios._io import with_settings


@given(st.floats(-50, 50), st.integers(1000, 1_000_000))
def test_quantise_error_at_most_half_a_count(q, cpr):
    lsb = 2 * math.pi / cpr
    qm = quantise(np.array([q]), cpr)[0]
    assert abs(qm - q) <= lsb / 2 * (1 + 1e-9)
    assert abs(qm / lsb - round(qm / lsb)) < 1e-6


def test_lowpass_is_the_exact_first_order_lag():
    """A constant raw velocity v: the filtered estimate is v (1 - alpha^k), alpha = exp(-2 pi fc Ts)."""
    Ts, fc, v = 0.002, 50.0, 2.0
    a = lowpass_coefficient(fc, Ts)
    assert a == math.exp(-2 * math.pi * fc * Ts)
    est, q_prev = 0.0, 0.0
    for k in range(1, 40):
        q = v * k * Ts
        est = velocity_estimate(q, q_prev, est, Ts, a)
        q_prev = q
        assert abs(est - v * (1 - a**k)) < 1e-12  # round-off of k recursions
    assert lowpass_coefficient(0.0, Ts) == 0.0  # no filter: the plain difference


def test_saturate():
    np.testing.assert_array_equal(saturate(np.array([300.0, -50.0]), np.array([240.0, 40.0])), [240.0, -40.0])
    np.testing.assert_array_equal(saturate(np.array([300.0]), None), [300.0])


# delay and saturation: the declared c_r is exceeded, and the run says so
@pytest.mark.filterwarnings("ignore::tvadapt._errors.BoundExceededWarning")
def test_delay_applies_the_previous_command_and_saturation_clips():
    sc = shortened("paper-two-link", duration=0.2)
    r = tvadapt.simulate(with_settings(sc, {"loop.delay": 1}))
    np.testing.assert_array_equal(r.tau[1:, 1], r.tau_cmd[:-1, 1])
    lim = np.array(sc.loop.torque_limit)
    np.testing.assert_array_equal(r.tau[1:], np.clip(r.tau_cmd[:-1], -lim, lim))
    np.testing.assert_array_equal(r.tau[0], [0.0, 0.0])  # nothing computed yet


def test_measured_positions_are_quantised_and_velocity_differenced():
    sc = shortened("paper-two-link", duration=0.1)
    r = tvadapt.simulate(sc)
    lsb = 2 * math.pi / sc.loop.counts_per_rev
    np.testing.assert_allclose(r.q_meas / lsb, np.round(r.q_meas / lsb), atol=1e-6)
    assert np.abs(r.q_meas - r.q).max() <= lsb / 2 * (1 + 1e-9)
    np.testing.assert_allclose(r.dq_meas[1:], np.diff(r.q_meas, axis=0) / sc.loop.Ts, rtol=1e-12, atol=1e-9)


def test_continuous_mode_runs_the_controller_every_substep():
    sc = with_settings(shortened("paper-single-link", duration=0.05), {"loop.mode": "continuous"})
    r = tvadapt.simulate(sc)
    assert r.t.shape[0] == round(0.05 / sc.loop.substep)
    np.testing.assert_array_equal(r.q_meas, r.q)  # ideal sensing
