"""The paper's results, as the issue states them, on the full-length built-in scenarios.

These are acceptance checks of the shipped scenarios (gains fixed in the scenario files, made by
`tvadapt design` with the command written there, not tuned to these numbers; the thresholds are the
issues' requirements, not what the files give).
"""

import numpy as np
import pytest

import tvadapt
from tvadapt.scenarios._io import with_settings


@pytest.fixture(scope="module")
def single_link():
    sc = tvadapt.scenario("paper-single-link")
    return {c: tvadapt.simulate(sc, c).metrics() for c in ("taylor-adaptive", "robust")}


@pytest.mark.parametrize("gains", ["hand-made", "designed"])
def test_single_link_adaptive_torque_is_50x_smoother_than_robust(gains):
    """Section 5's claim on the paper's own laws: (22) switching with sgn against (25), with the hand-made
    pole-placement gains and with the built-in designed gains (the boundary layer the robust law's design chose
    removed, as `tvadapt reproduce`'s variant paper-single-link-22 does: (22) has none)."""
    from tvadapt.controllers._build import effective_gains
    from tvadapt.experiments.study import hand_made
    from tvadapt.scenarios._io import with_settings
    if gains == "hand-made":
        sc = hand_made("paper-single-link")
    else:
        sc = with_settings(tvadapt.scenario("paper-single-link"), {("controllers", "robust", "boundary_layer"): 0.0})
    a, r = (tvadapt.simulate(sc, c).metrics() for c in ("taylor-adaptive", "robust"))
    assert effective_gains(sc, "robust").boundary_layer == 0.0  # (22) as the paper writes it: sgn
    assert a["settle_time"] == 1.0
    assert a["torque_variation_per_s"][0] <= r["torque_variation_per_s"][0] / 50


def test_single_link_adaptive_peak_error_after_1s(single_link):
    assert single_link["taylor-adaptive"]["peak_error_settled"][0] <= 1.5e-3
    assert single_link["taylor-adaptive"]["estimates_within_sets"]


def test_two_link_ideal_peak_error_after_10s():
    m = tvadapt.simulate(tvadapt.scenario("paper-two-link-ideal")).metrics()
    assert m["settle_time"] == 10.0 and m["status"] == "ok"
    assert m["peak_error_settled"][0] <= 1e-4
    assert m["peak_torque"][0] <= 240.0


def test_two_link_resolver_differenced_velocity_peak_error_after_10s():
    sc = tvadapt.scenario("paper-two-link")
    assert sc.loop.counts_per_rev == 156400 and sc.loop.velocity == "difference" and sc.loop.delay == 0
    m = tvadapt.simulate(sc).metrics()
    assert m["peak_error_settled"][0] <= 3e-4
    assert m["peak_torque"][0] <= 240.0 and m["estimates_within_sets"]


def test_bounds_at_T_4ms_are_the_papers_28():
    """(28)'s 0.002, 0.95, 0.085 are c_I T^2/2, c_I T, c_d T^2/2 at T = 4 ms (docs/corrections.md).

    On the paper's own Section 5 law (p = 2, r = 2, (26) from the signals): the hand-made file, whose comments
    derive it; the built-in scenario's design has r = 3, whose bound (9) is another."""
    from tvadapt.experiments.study import hand_made
    sc = with_settings(hand_made("paper-single-link"), {"control.gains.interval": 0.004})
    D = tvadapt.make_controller(sc).design
    np.testing.assert_allclose([D.dphi[0], D.ddphi[0], D.dd[0]], [0.0019, 0.947, 0.0853], rtol=0.01)
