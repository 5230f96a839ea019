"""The claims table's verdicts are computed from the measured and stated numbers, with stated tolerances.

References are transcribed here from the paper's formulas (docs/method.md): the residue bounds at order 2 are
``c T^2 / 2`` (5), (9) and ``c T`` (7) with (26)'s 1/2 on the rate term, c_I = 1.5 (4 pi)^2 and
c_d = 120 (3 pi)^2 (Section 5); a sinusoid of amplitude A and frequency f has peak derivative 2 pi f A.

Mutations these catch (each applied, the tests run and seen to fail, reverted): either verdict function made to
return the constant the table had before (``bounds_28_verdict`` never ``HOLDS``: always does-not-hold;
``derivative_verdict`` never ``HOLDS``: always not-comparable) fails the "holds" cases below. The full reproduction
gives the same two verdicts as before (its numbers have not changed), now computed.
"""

import math

import pytest

from tvadapt.experiments._claims import FAILS, HOLDS, NA, bounds_28_verdict, derivative_verdict, printed_tolerance

C_I, C_D = 1.5 * (4 * math.pi) ** 2, 120 * (3 * math.pi) ** 2
PRINTED = ("0.002", "0.95", "0.085")


def bounds(T, half=True):
    """(5), (7), (9) at order 2 for the single link; ``half``: (26)'s 1/2 on the rate term."""
    return C_I * T**2 / 2, (0.5 if half else 1.0) * C_I * T, C_D * T**2 / 2


@pytest.mark.parametrize(("printed", "tol"), [("0.002", 5e-4), ("0.95", 5e-3), ("0.085", 5e-4), ("120", 0.5)])
def test_printed_tolerance_is_half_a_unit_in_the_last_digit(printed, tol):
    assert printed_tolerance(printed) == pytest.approx(tol, rel=1e-12)


def test_28_does_not_hold_at_2_ms_and_its_numbers_are_those_of_4_ms():
    verdict, reason = bounds_28_verdict(PRINTED, bounds(0.002), bounds(0.004, half=False))
    assert verdict == FAILS and "twice the stated T" in reason


def test_28_would_hold_if_the_printed_numbers_were_the_2_ms_bounds():
    b = bounds(0.002)  # 0.000474, 0.237, 0.0213
    verdict, _ = bounds_28_verdict(("0.0005", "0.24", "0.021"), b, bounds(0.004))
    assert verdict == HOLDS
    # one digit off in the last place (beyond half a unit): not a match
    assert bounds_28_verdict(("0.0005", "0.24", "0.022"), b, bounds(0.004))[0] == FAILS


def test_6000_is_not_comparable_holds_or_fails_by_the_numbers():
    sine = 2 * math.pi * 3.1 * 120  # 2337 N m/s
    assert derivative_verdict(6000.0, sine, 120.0, 3.1)[0] == NA  # the paper's numbers disagree among themselves
    assert derivative_verdict(6000.0, 6000.0 * 1.09, 120.0, 3.1)[0] == HOLDS  # within 10% of the stated value
    assert derivative_verdict(6000.0, 6000.0 * 1.11, 120.0, 3.1)[0] == NA
    # a stated value the paper's own amplitude and frequency support: a measured value 20% off does not hold
    assert derivative_verdict(sine, 0.8 * sine, 120.0, 3.1)[0] == FAILS
    assert derivative_verdict(sine, 0.95 * sine, 120.0, 3.1)[0] == HOLDS
