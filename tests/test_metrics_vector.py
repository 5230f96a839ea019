"""The vectorised P (13) used by the metrics equals the scalar projection_function sample by sample."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import tvadapt
from tvadapt.equations._projection import projection_function
from tvadapt.simulation._metrics import estimates_within_sets, group_P, projection_values


@settings(max_examples=60, deadline=None)
@given(m=st.integers(1, 5), seed=st.integers(0, 2**32 - 1), q=st.sampled_from([2.0, 4.0, 8.0, 16.0]),
       eps=st.floats(0.01, 0.9), spread=st.sampled_from([1e-3, 1.0, 1e3, 1e60]))
def test_vectorised_P_equals_the_scalar_one(m, seed, q, eps, spread):
    rng = np.random.default_rng(seed)
    centre, half = rng.normal(size=m), rng.uniform(0.1, 3.0, m)
    theta = centre + half * rng.normal(size=(50, m)) * spread
    theta[0] = centre  # umax = 0
    theta[1, 0] = centre[0] + half[0] * 1e300  # umax^q overflows: inf
    want = np.array([projection_function(row, centre, half, eps, q) for row in theta])
    got = projection_values(theta, centre, half, eps, q)
    assert np.array_equal(np.isinf(got), np.isinf(want))
    fin = np.isfinite(want)
    # same formula and summation order; 1e-13 leaves room for a last-ulp difference in a vectorised pow
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-13, atol=1e-13 * (2.0 / eps))


def test_metrics_flag_is_the_scalar_check_on_a_run():
    from conftest import shortened
    r = tvadapt.simulate(shortened("paper-two-link", duration=0.3), progress=False)
    D = r.design
    P = group_P(r)
    for g in range(len(D.group_names)):
        idx = D.group == g
        scalar = [projection_function(th[idx], D.centre[idx], D.half_width[idx], D.eps[g], D.q_exp[g]) for th in r.theta]
        np.testing.assert_allclose(P[:, g], scalar, rtol=1e-13, atol=1e-13)
    assert estimates_within_sets(r) == bool(np.all(P <= 1.0 + 1e-12))
