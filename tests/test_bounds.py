"""The run's check of declared derivative bounds (tvadapt.simulation._bounds) against closed forms.

Reference: a sinusoid A sin(w t) has sup|f^(p)| = A w^p exactly. The p-th divided difference over samples Ts apart
equals f^(p) at a point between them, so the measured value is at most A w^p (up to round-off, 1e-9 relative here:
third differences of values ~1 at Ts = 2 ms lose about 1e-16 / Ts^3 ~ 1e-8 absolute against A w^3 ~ 1e3) and, for
a sampled sinusoid, close to it: within (w p Ts)^2 / 24 relative (the smoothing of a difference over p Ts) plus
(w Ts)^2 / 8 (the samples miss the peak by at most half a sample).
"""

import types
import warnings

import numpy as np
import pytest

from tvadapt._errors import BoundExceededWarning
from tvadapt.simulation._bounds import realised_sup, warn_exceeded_bounds

Ts, A, W = 0.002, 2.0, 10.0


def sine():
    t = np.arange(0.0, 3.0, Ts)
    return t, A * np.sin(W * t + 0.3)


@pytest.mark.parametrize("p", [1, 2, 3])
def test_realised_sup_is_a_tight_lower_bound_of_the_sinusoids(p):
    _, x = sine()
    got = realised_sup(x, p, Ts)
    exact = A * W**p
    assert got <= exact * (1 + 1e-9)
    assert got >= exact * (1 - (W * p * Ts) ** 2 / 24 - (W * Ts) ** 2 / 8 - 1e-9)


def test_the_first_sample_is_left_out():
    """A jump between t = 0 and Ts (sgn(0) of a joint at rest) does not count; the same jump later does."""
    _, x = sine()
    y = x.copy()
    y[0] += 1.0
    assert realised_sup(y, 3, Ts) == realised_sup(x, 3, Ts)
    y = x.copy()
    y[5] += 1.0
    assert realised_sup(y, 3, Ts) > 1e8


def design(c_phi, c_d, order_phi=(2,), order_d=3):
    return types.SimpleNamespace(name="taylor-adaptive", Ts=Ts, c_phi=np.array(c_phi, float), c_d=np.array(c_d, float),
                                 order_phi=np.array(order_phi), order_d=order_d,
                                 model=types.SimpleNamespace(parameter_names=("I",)))


def test_a_declared_bound_below_the_run_warns_naming_the_key():
    _, x = sine()
    phi, d = x[:, None], 50 * x[:, None]  # sup|phi''| = 200, sup|d'''| = 50 * 2000 = 1e5
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert warn_exceeded_bounds(design([201.0], [1.01e5]), phi, d) == []  # bounds that hold: silent
    with pytest.warns(BoundExceededWarning, match=r"derivative_bound\.I = 190 is exceeded"):
        warn_exceeded_bounds(design([190.0], [1.01e5]), phi, d)
    with pytest.warns(BoundExceededWarning, match=r"disturbance_derivative_bound\[0\] = 90000 is exceeded"):
        warn_exceeded_bounds(design([201.0], [9e4]), phi, d)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert warn_exceeded_bounds(design([0.0], [0.0]), phi, d) == []  # no bound declared or computed: nothing
