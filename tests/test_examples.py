"""The scenario files in examples/ run as documented.

``paper-two-link-delay-tuned.toml`` is issue 6's delay target: the paper's two-link twin with one
sample of computation delay and a tuned taylor-adaptive law. The thresholds are the issue's
requirement (link-1 peak error after the 10 s settling time at most 2.5e-4 rad, the command within
the 240 N m limit before saturation at every sample, the estimates in their sets), not the value
the file happens to give (1.9e-4 rad when it was written).
"""

from __future__ import annotations

from pathlib import Path

import pytest

import tvadapt

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


# the tuned file's c_r = 6e4 is a tuned gain, not a bound of d''' (3.7e8 with delay): the run says so
@pytest.mark.filterwarnings("ignore::tvadapt._errors.BoundExceededWarning")
def test_tuned_delay_example_meets_the_issue_target():
    sc = tvadapt.scenario(str(EXAMPLES / "paper-two-link-delay-tuned.toml"))
    assert sc.loop.delay == 1 and sc.loop.velocity == "difference" and sc.loop.counts_per_rev == 156400
    assert sc.loop.settle_time == 10.0 and sc.loop.torque_limit[0] == 240.0
    m = tvadapt.simulate(sc, "taylor-adaptive").metrics()
    assert m["status"] == "ok" and m["estimates_within_sets"]
    assert m["peak_error_settled"][0] <= 2.5e-4
    assert m["peak_torque_command"][0] <= 240.0 and m["saturated_fraction"][0] == 0.0
    assert m["peak_robust_term"][0] > 0.0  # the paper's robust term is on, not tuned away
