"""Every row of the claims table recomputed from constructed measurements on both sides of its tolerance.

The inputs ``evaluate()`` reads (each run's result signals and metrics) are built here from closed forms, no simulation:
a ramp clipped at +-c0 with slope c1 has sup|I - nominal| = c0 and sup|dI/dt| = c1 exactly (central differences are
exact on a line); a sinusoid on an FFT bin (100 s after settling at 1 ms: bins every 0.01 Hz) has its frequency as the
dominant line's; mean, peak and ratios are read off the numbers given. Each tolerance is the paper reading stated in
docs/corrections.md, written here independently of the code's constants: 1% on (23)'s coefficients, 50x for
"significant"/"far smaller"/"much smoother", the paper's 0.04 rad, 10% on the disturbance and the inertia, 5% on link
2's speed, 15% / 5% on the torque's line. "Inside" is 0.95 of the tolerance off the paper's number, "outside" 1.05 of
it: the margin, 5% of the tolerance (0.05% of the value on the 1% coefficients, whose ramps are exact), is wider
than the construction's errors (sampled peaks and differenced sines: below 0.1% of a 10% tolerance's value, frequencies
on their bins).

Mutations these catch (each applied to src/tvadapt/experiments/_claims.py, this file run and seen to fail, reverted):
any tolerance loosened tenfold; the chattering factor 50 -> 5; any row's verdict made the constant HOLDS.
"""

from __future__ import annotations

import functools
import math
from types import SimpleNamespace

import numpy as np
import pytest

import tvadapt
from tvadapt.experiments import _claims
from tvadapt.experiments._claims import FAILS, HOLDS, NA, evaluate, to_markdown

TS, SETTLE, AFTER = 1e-3, 2.0, 100.0  # 100 s after settling: FFT bins 0.01 Hz apart
NOMINAL_I = 3.0  # the robust law's nominal inertia in paper-single-link ([controllers.robust.nominal] I = 3)

# the paper's numbers and the tolerances the table states for them (docs/corrections.md's reading)
BASE = dict(c0=1.5, c1=18.8, c2=120.0, tv_a=1.0e3, chatter=200.0, robust_ratio=200.0,
            peak_error=0.01, d_amp=120.0, d_freq=3.1, I_ptp=0.23, I_freq=6.2, I_rate=4.8, w2=20.0,
            tau_gain=1.0, tau_freq=3.1, within=(True, True, True), d_spike=None, lyapunov=True)

ROW = {"chatter": 0, "smaller": 1, "bounds28": 2, "peak": 3, "disturbance": 4, "derivative": 5, "inertia": 6,
       "speed": 7, "torque": 8, "projection": 9, "theorem": 10}
BASELINE = {"bounds28": FAILS, "derivative": NA, "theorem": NA}  # the rest hold in the baseline


def _inertia(t, ptp, freq, rate):
    """I0 + a sin(wt) + b sin(3wt): its peak-to-peak is 2 (a - b) (extremes at wt = pi/2 + k pi) and its peak rate
    w (a + 3 b) (at wt = k pi), both while -a/27 < b < a/9; a, b solved for the given peak-to-peak and rate."""
    w = 2 * math.pi * freq
    # a - b = ptp/2, a + 3b = rate/w
    b = (rate / w - ptp / 2) / 4
    a = ptp / 2 + b
    assert -a / 27 < b < a / 9
    return 2.0 + a * np.sin(w * t) + b * np.sin(3 * w * t)


def _on_bin(f):
    return round(f * AFTER) / AFTER


@functools.cache
def _single_link():
    return tvadapt.scenario("paper-single-link")


def fake_runs(**kw):
    p = {**BASE, **kw}
    single = _single_link()
    # single link: inertia a clipped ramp (sup|I - nominal| = c0, sup|dI/dt| = c1), disturbance peak c2 (at t = 0.25)
    t1 = np.linspace(0.0, 1.0, 10001)
    I1 = NOMINAL_I + np.clip(p["c1"] * (t1 - 0.5), -p["c0"], p["c0"])
    d1 = p["c2"] * np.sin(2 * math.pi * t1)
    design = SimpleNamespace(dphi=np.array([1.6]), ddphi=np.array([20.0]), dd=np.array([130.0]))
    sl_r = SimpleNamespace(scenario=single, design=design, t=t1, phi_true=I1[:, None], d_true=d1[:, None])
    tv_a, tv_r = p["tv_a"], p["tv_a"] * p["chatter"]
    robust_a = 0.5
    sl_am = dict(torque_variation_per_s=[tv_a], peak_robust_term=[robust_a], settle_time=SETTLE, peak_error_settled=[1e-4],
                 estimates_within_sets=p["within"][2])
    if p["lyapunov"]:
        sl_am["lyapunov"] = dict(boundaries=10, positive_jump_fraction=0.9, largest_jump=1e-3)  # 90%: 101 x would print 91%
    sl_rm = dict(torque_variation_per_s=[tv_r], peak_robust_term=[robust_a * p["robust_ratio"]], peak_error_settled=[1e-3])
    sl_bm = dict(torque_variation_per_s=[3 * tv_a])
    # two link: 2 s of settling then 100 s; every line on an FFT bin
    t = np.arange(int(round((SETTLE + AFTER) / TS))) * TS
    fd, fI, ft = _on_bin(p["d_freq"]), _on_bin(p["I_freq"]), _on_bin(p["tau_freq"])
    d = p["d_amp"] * np.sin(2 * math.pi * fd * t)
    if p["d_spike"] is not None:  # a value at the first settled sample, t = settle_time exactly
        d[int(round(SETTLE / TS))] = p["d_spike"]
    inertia = _inertia(t, p["I_ptp"], fI, p["I_rate"])
    dq = np.stack([np.zeros_like(t), p["w2"] + 1.5 * np.sin(2 * math.pi * 3.1 * t)], axis=1)
    tau = np.stack([p["tau_gain"] * p["d_amp"] * np.sin(2 * math.pi * ft * t), np.full_like(t, 4.0)], axis=1)
    tl_a = SimpleNamespace(t=t, scenario=SimpleNamespace(loop=SimpleNamespace(settle_time=SETTLE)),
                           d_true=np.stack([d, 0 * d], axis=1), phi_true=inertia[:, None], dq=dq, tau=tau)
    tl_am = dict(peak_error_settled=[p["peak_error"] / 2], peak_error=[p["peak_error"]], settle_time=SETTLE,
                 torque_variation_per_s=[5e3], estimates_within_sets=p["within"][0])
    return {("paper-single-link-22", "robust"): (sl_r, sl_rm), ("paper-single-link", "robust"): (None, sl_bm),
            ("paper-single-link", "taylor-adaptive"): (None, sl_am), ("paper-two-link", "taylor-adaptive"): (tl_a, tl_am),
            ("paper-two-link-ideal", "taylor-adaptive"): (None, dict(estimates_within_sets=p["within"][1]))}


def verdicts(**kw):
    table = evaluate(fake_runs(**kw))
    return {name: table[i]["verdict"] for name, i in ROW.items()}


def expect(**flipped):
    return {name: flipped.get(name, BASELINE.get(name, HOLDS)) for name in ROW}


def test_the_baseline_holds_everywhere_the_paper_can_be_compared():
    table = evaluate(fake_runs())
    assert [c["notes_row"] for c in table] == [1, 2, None, 3, 4, 4, 5, 6, 7, 8, None]
    assert verdicts() == expect()
    assert to_markdown(table).count("**holds**") == 8


def _sides(paper, tol):
    """(inside, outside) pairs below and above the paper's number: 0.95 and 1.05 of the tolerance off it (a number
    the verdict compares with moved by more than 5% of the tolerance fails one of them)."""
    return [(paper * (1 + s * 0.95 * tol), paper * (1 + s * 1.05 * tol)) for s in (-1, 1)]


@pytest.mark.parametrize(("key", "paper", "tol", "rows"), [
    ("c0", 1.5, 0.01, ["chatter"]), ("c1", 18.8, 0.01, ["chatter"]), ("c2", 120.0, 0.01, ["chatter"]),
    ("d_amp", 120.0, 0.10, ["disturbance"]), ("d_freq", 3.1, 0.10, ["disturbance"]),
    ("I_ptp", 0.23, 0.10, ["inertia"]), ("I_freq", 6.2, 0.10, ["inertia"]), ("I_rate", 4.8, 0.10, ["inertia"]),
    ("w2", 20.0, 0.05, ["speed"]), ("tau_gain", 1.0, 0.15, ["torque"]), ("tau_freq", 3.1, 0.05, ["torque"]),
])
def test_each_tolerance_separates_holds_from_does_not_hold(key, paper, tol, rows):
    for inside, outside in _sides(paper, tol):
        kw_in, kw_out = {key: inside}, {key: outside}
        if key == "d_freq":  # the torque follows the disturbance's line (row 7 compares the two)
            kw_in["tau_freq"], kw_out["tau_freq"] = inside, outside
        if key == "d_amp":
            kw_in["c2"] = kw_out["c2"] = 120.0
        assert verdicts(**kw_in) == expect(), (key, inside)
        assert verdicts(**kw_out) == expect(**dict.fromkeys(rows, FAILS)), (key, outside)


@pytest.mark.parametrize("key", ["chatter", "robust_ratio"])
def test_chattering_and_smoothness_need_at_least_50x(key):
    rows = ["chatter", "smaller"] if key == "chatter" else ["smaller"]
    assert verdicts(**{key: 50.0}) == expect()  # "at least 50x": 50 itself holds
    assert verdicts(**{key: 45.0}) == expect(**dict.fromkeys(rows, FAILS))
    assert verdicts(**{key: 6.0}) == expect(**dict.fromkeys(rows, FAILS))  # 5x would do under a 5x reading


def test_the_peak_error_is_held_to_the_papers_004_rad_over_the_whole_run():
    assert verdicts(peak_error=0.039) == expect()
    assert verdicts(peak_error=0.041) == expect(peak=FAILS)  # the settled peak (half of it, 0.0205) is not what counts


@pytest.mark.parametrize("which", [0, 1, 2])
def test_one_estimate_outside_its_set_in_any_scenario_fails_the_projection_row(which):
    within = [True, True, True]
    within[which] = False
    assert verdicts(within=tuple(within)) == expect(projection=FAILS)


def test_the_derivative_row_is_computed_from_the_disturbance():
    # 120 N m at 3.1 Hz: 2 pi f A = 2337 N m/s, far from the stated 6000 and so not comparable; a 120 N m sinusoid at
    # 7.96 Hz has 2 pi f A = 6000: the derivative holds (and the frequency row fails, 157% off 3.1 Hz)
    table = evaluate(fake_runs())
    assert table[ROW["derivative"]]["verdict"] == NA and "2337" in table[ROW["derivative"]]["reason"]
    f = 6000.0 / (2 * math.pi * 120.0)
    assert verdicts(d_freq=f, tau_freq=f) == expect(derivative=HOLDS, disturbance=FAILS)


def test_every_reason_states_the_tolerance_its_verdict_uses():
    """The reason text is generated from the constant the verdict compares with: change the number and both move."""
    table = evaluate(fake_runs())
    reasons = {name: table[i]["reason"] for name, i in ROW.items()}
    assert "tolerance 1% on each coefficient" in reasons["chatter"] and "at least 50x" in reasons["chatter"]
    assert "at least 50x" in reasons["smaller"]
    assert "0.04 rad" in reasons["peak"]
    assert "tolerance 10%" in reasons["disturbance"] and "tolerance 10%" in reasons["inertia"]
    assert "tolerance 5%" in reasons["speed"]
    assert "tolerance 15% on amplitude, 5% on frequency" in reasons["torque"]
    assert reasons["projection"].startswith("holds by construction")
    assert reasons["theorem"].startswith("not comparable whatever the numbers")


def test_a_changed_tolerance_changes_the_reason_with_the_verdict(monkeypatch):
    monkeypatch.setattr(_claims, "SPEED_TOLERANCE", 0.5)
    table = evaluate(fake_runs(w2=28.0))  # 40% off: holds under a 50% tolerance, and the reason says 50%
    assert table[ROW["speed"]]["verdict"] == HOLDS and "tolerance 50%" in table[ROW["speed"]]["reason"]


def test_the_measured_column_reports_the_numbers_the_verdicts_use():
    """Each row's 'measured' text gives the constructed numbers, computed here by hand: the ratios 300x and 120x, the
    robust term 0.5 x 120 = 60 N m, a 115 N m disturbance line at 3.10 Hz with peak derivative 2 pi 3.1 115 = 2240 N m/s,
    the torque's line 0.9 x 115 = 103.5 N m, (28)'s bounds c_I T^2/2 = 1.5 (4 pi)^2 8e-6 = 0.0019 at 4 ms, and so on."""
    table = evaluate(fake_runs(chatter=300.0, robust_ratio=120.0, tau_gain=0.9, d_amp=115.0, w2=19.5, peak_error=0.02,
                               I_ptp=0.22, I_rate=4.6))
    got = {name: table[i]["measured"] for name, i in ROW.items()}
    assert got["chatter"] == ("bounds from the plant's signals: sup|I_hat - I| = 1.500, sup|dI/dt| = 18.80, sup|d| = 120.0 (the "
                              "designed robust law's own, with its margins: 1.6, 20, 130); (22) switching with sgn: torque "
                              "variation 3e+05 N m/s against the Taylor law's 1e+03 (300x), the robust term up to 60 N m; the "
                              "built-in robust law, designed with a boundary layer, 3e+03 N m/s (3x)")
    assert got["smaller"] == ("peak robust term 0.5 N m vs 60 N m (120x smaller); torque variation 1e+03 vs 3e+05 N m/s (300x "
                              "smoother); peak error after 2 s 1.00e-04 rad vs 1.00e-03 rad")
    assert got["bounds28"] == ("c_I T^2/2, c_I T, c_d T^2/2 = 0.0019, 0.947, 0.0853 at T = 4 ms; at T = 2 ms (with the 1/2 of "
                               "(26)) 0.00047, 0.237, 0.0213")
    assert got["peak"] == "digital twin (resolver, differenced velocity): peak |e1| 2.00e-02 rad over the run, 1.00e-02 rad after 2 s"
    assert got["disturbance"] == "dominant line 115.0 N m at 3.10 Hz; peak |d| 115.0 N m (after 2 s)"
    assert got["derivative"] == "2240 N m/s (a 120 N m sinusoid at 3.1 Hz has 2 pi f A = 2337 N m/s)"
    assert got["inertia"] == "0.220 kg m^2 peak-to-peak, 6.20 Hz, peak derivative 4.60 kg m^2/s"
    assert got["speed"] == "mean 19.50 rad/s after 2 s (ripple 18.0 to 21.0 rad/s)"
    assert got["torque"] == ("torque's dominant line 103.5 N m at 3.10 Hz vs the disturbance's 115.0 N m at 3.10 Hz; torque "
                             "variation 5e+03 N m/s (quantisation chatter)")
    assert got["projection"] == "P <= 1 at every sample for every group: True (single-link, two-link, two-link ideal)"
    assert got["theorem"] == ("single link: 10 interval boundaries, V jumps up at 90% of them (largest +1.00e-03); peak error "
                              "after settling 1.00e-04 rad, not zero")


def test_the_table_as_markdown():
    """to_markdown against the text written out by hand: the header, '-' for a row outside the paper's list, the
    verdict in bold, a '|' inside a cell escaped, an entry without a reason an empty last cell."""
    claims = [dict(claim="a | b", notes_row=3, where="6.2", paper="p", measured="m", verdict=HOLDS, reason="r"),
              dict(claim="c", notes_row=None, where="4", paper="q", measured="|x|", verdict=NA)]
    assert to_markdown(claims) == (
        "# The paper's claims, checked\n\n"
        "Measured by `tvadapt reproduce`. *row*: the claim's row in the paper's list of claims (tvadapt's "
        "docs/corrections.md); '-' for the further claims checked here.\n\n"
        "| # | row | claim | where | paper | measured | verdict | reason |\n"
        "|---|---|---|---|---|---|---|---|\n"
        "| 1 | 3 | a \\| b | 6.2 | p | m | **holds** | r |\n"
        "| 2 | - | c | 4 | q | \\|x\\| | **not-comparable** |  |\n")


def test_the_first_settled_sample_counts():
    """After settling is t >= settle_time (as the metrics count it): a 125 N m value at t = settle_time exactly is the
    peak the table reports."""
    table = evaluate(fake_runs(d_spike=125.0))
    assert table[ROW["disturbance"]]["measured"] == "dominant line 120.0 N m at 3.10 Hz; peak |d| 125.0 N m (after 2 s)"


def test_a_run_without_the_lyapunov_record_reports_zeros():
    table = evaluate(fake_runs(lyapunov=False))
    assert table[ROW["theorem"]]["measured"] == ("single link: 0 interval boundaries, V jumps up at 0% of them (largest "
                                                 "+0.00e+00); peak error after settling 1.00e-04 rad, not zero")


def test_the_derivative_rows_reason_names_the_papers_numbers():
    table = evaluate(fake_runs())
    assert table[ROW["derivative"]]["reason"] == (
        "not reproducible from the paper's own numbers: its amplitude and frequency imply about 2337 (2 pi f A), more than "
        "10% from 6000; the stated value likely comes from differentiating measured (noisy) hardware signals, which the "
        "twin does not have")


def test_the_bounds_are_inclusive_and_the_papers_below_is_strict():
    """'within' a tolerance includes it (numbers exact in binary: 1.5 is 50% off 1.0); half a unit in the last printed
    digit rounds to it (120.5 against "120"); "below 0.04 rad" excludes 0.04 itself."""
    assert _claims._within(1.5, 1.0, 0.5) and _claims._within(0.75, 1.0, 0.25) and not _claims._within(1.5, 1.0, 0.4375)
    assert _claims.matches_printed([120.5, 0.25], ["120", "0.2"]) and not _claims.matches_printed([120.625], ["120"])
    assert _claims.peak_error_verdict(0.04)[0] == FAILS and _claims.peak_error_verdict(0.0399)[0] == HOLDS


def test_a_wrong_number_of_values_is_an_error_not_a_partial_check():
    with pytest.raises(ValueError):
        _claims.matches_printed([0.002, 0.95], ["0.002", "0.95", "0.085"])
    with pytest.raises(ValueError):
        _claims.chattering_verdict((1.5, 18.8), 1e5, 1e3)
