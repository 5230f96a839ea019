"""The paper's claims, each checked against what tvadapt measured.

One entry per claim: ``claim``, ``where`` (section, figure), ``paper`` (what it says),
``measured``, ``verdict`` in {holds, does-not-hold, not-comparable}, ``reason``, and
``notes_row``: the row of the paper's claims list (docs/corrections.md) that the entry
checks (row 4, the disturbance, is checked in two entries: its amplitude and frequency, and its
derivative), or null for the two further claims checked here ((28)'s numbers, Theorem 4.1). Each verdict is computed
by a function of the measured numbers (``*_verdict``) against a tolerance written once, as a module constant, and
the reason states it from that number; a row that holds by construction, and one not computed, says so in its
reason; where the twin cannot measure what the paper measured it says why.
"""

from __future__ import annotations

import math

import numpy as np

from ..controllers import _robust, _taylor_adaptive
from ..equations._taylor import residue_bound, residue_rate_bound

ROBUST = _robust.ROBUST.name
TAYLOR = _taylor_adaptive.TAYLOR_ADAPTIVE.name

HOLDS, FAILS, NA = "holds", "does-not-hold", "not-comparable"


def _dominant(t, x):
    """Amplitude and frequency (Hz) of a signal's dominant spectral line.

    Hann-windowed FFT; the amplitude is ``2 |X_k| / sum(window)`` at the peak bin (exact for a
    sinusoid on a bin, within 15% between bins), so broadband noise such as quantisation
    chatter does not count as amplitude.
    """
    x = x - x.mean()
    w = np.hanning(x.shape[0])
    f = np.fft.rfftfreq(x.shape[0], t[1] - t[0])
    X = np.abs(np.fft.rfft(x * w))
    k = 1 + int(np.argmax(X[1:]))
    return float(2.0 * X[k] / w.sum()), float(f[k])


def _within(measured, paper, rel):
    return abs(measured - paper) <= rel * abs(paper)


def printed_tolerance(printed: str) -> float:
    """Half a unit in the last digit of a number as printed ("0.002" -> 0.0005, "0.95" -> 0.005, "120" -> 0.5)."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 0.5 * 10.0 ** (-decimals)


def matches_printed(values, printed) -> bool:
    """Every value rounds to the paper's printed number (within half a unit of its last digit)."""
    return all(abs(v - float(p)) <= printed_tolerance(p) for v, p in zip(values, printed, strict=True))


def bounds_28_verdict(printed, at_stated, at_double) -> tuple[str, str]:
    """(28)'s printed coefficients against the bounds (5), (7), (9) computed at the stated T and at 2 T.

    Holds when the bounds at the stated T round to the printed numbers (half a unit in the last printed digit);
    otherwise does not hold, and the reason says whether the numbers are those of 2 T."""
    if matches_printed(at_stated, printed):
        return HOLDS, "the bounds at the stated T round to the printed numbers (half a unit in the last digit)"
    if matches_printed(at_double, printed):
        return FAILS, ("the printed numbers are the bounds at twice the stated T (they round to them, half a unit in "
                       "the last digit), not at the T stated; tvadapt computes them from T")
    return FAILS, "the printed numbers are the bounds neither at the stated T nor at twice it (half a unit in the last digit)"


# Every tolerance of the table, written once: each verdict below compares with these and each reason states them
# from these (formatted from the number, so the two cannot drift apart).
COEFFICIENT_TOLERANCE = 0.01  # relative, on each of (23)'s three coefficients 1.5, 18.8, 120
CHATTER_FACTOR = 50.0  # 'significant chattering', 'far smaller', 'much smoother': at least this ratio
PEAK_ERROR_LIMIT = 0.04  # rad: the paper's own bound on the experiment's link-1 error (a bound, not a tolerance)
DISTURBANCE_TOLERANCE = 0.1  # relative, on the disturbance's amplitude and frequency
DERIVATIVE_TOLERANCE = 0.1  # relative, as for the disturbance's amplitude and frequency
INERTIA_TOLERANCE = 0.1  # relative, on the inertia's peak-to-peak, frequency and peak derivative
SPEED_TOLERANCE = 0.05  # relative, on link 2's mean speed
TORQUE_AMPLITUDE_TOLERANCE = 0.15  # relative, the torque's dominant line against the disturbance's
TORQUE_FREQUENCY_TOLERANCE = 0.05

COEFFICIENTS_23 = (1.5, 18.8, 120.0)


def _pct(rel: float) -> str:
    """A relative tolerance as the reasons print it (0.01 -> "1%", 0.15 -> "15%", 0.005 -> "0.5%")."""
    return f"{100 * rel:g}%"


def chattering_verdict(coeffs, tv_robust, tv_adaptive) -> tuple[str, str]:
    """Row 1: (23)'s coefficients each within COEFFICIENT_TOLERANCE of 1.5, 18.8, 120 and (22)'s torque variation at
    least CHATTER_FACTOR times the adaptive law's."""
    ok = all(_within(c, p, COEFFICIENT_TOLERANCE) for c, p in zip(coeffs, COEFFICIENTS_23, strict=True))
    verdict = HOLDS if ok and tv_robust >= CHATTER_FACTOR * tv_adaptive else FAILS
    return verdict, (f"tolerance {_pct(COEFFICIENT_TOLERANCE)} on each coefficient; 'significant chattering' read as a "
                     f"torque variation at least {CHATTER_FACTOR:g}x the adaptive law's; (22) as stated (sgn, the variant "
                     "paper-single-link-22: the built-in designed gains with the boundary layer its design chose removed) "
                     "against the built-in Taylor law; tvadapt's n-DOF robust law weighs sup|dI/dt| by 1/2 |dq + dq_r| "
                     "(from V = 1/2 s^T M s) where (22) uses |dq|: the same along the trajectory")


def smaller_smoother_verdict(variation_ratio, robust_term_ratio) -> tuple[str, str]:
    """Row 2: (22)'s torque variation and peak robust term each at least CHATTER_FACTOR times the adaptive law's."""
    ok = variation_ratio >= CHATTER_FACTOR and robust_term_ratio >= CHATTER_FACTOR
    return (HOLDS if ok else FAILS,
            f"'far smaller' and 'much smoother' read as at least {CHATTER_FACTOR:g}x; (22) as stated (sgn: paper-single-link-22)")


def peak_error_verdict(peak) -> tuple[str, str]:
    """Row 3: the link-1 peak error over the whole run below the paper's PEAK_ERROR_LIMIT."""
    return (HOLDS if peak < PEAK_ERROR_LIMIT else FAILS,
            f"peak |e1| over the whole run below the paper's {PEAK_ERROR_LIMIT:g} rad; a twin, not the hardware: unmodelled "
            "effects (resolver noise beyond quantisation, motor dynamics) are absent, so it is far below")


def disturbance_verdict(peak, frequency) -> tuple[str, str]:
    """Row 4: the disturbance's peak and dominant frequency each within DISTURBANCE_TOLERANCE of 120 N m, 3.1 Hz."""
    ok = _within(peak, 120.0, DISTURBANCE_TOLERANCE) and _within(frequency, 3.1, DISTURBANCE_TOLERANCE)
    return (HOLDS if ok else FAILS,
            f"amplitude read as peak |d| (the signal is periodic, not a pure sinusoid); tolerance {_pct(DISTURBANCE_TOLERANCE)}")


def inertia_verdict(peak_to_peak, frequency, peak_derivative) -> tuple[str, str]:
    """Row 5: the inertia's peak-to-peak, dominant frequency and peak derivative each within INERTIA_TOLERANCE of
    0.23 kg m^2, 6.2 Hz, 4.8 kg m^2/s."""
    ok = (_within(peak_to_peak, 0.23, INERTIA_TOLERANCE) and _within(frequency, 6.2, INERTIA_TOLERANCE)
          and _within(peak_derivative, 4.8, INERTIA_TOLERANCE))
    return HOLDS if ok else FAILS, f"tolerance {_pct(INERTIA_TOLERANCE)}; (34) gives peak-to-peak p3^2/p2 = 0.225 exactly"


def speed_verdict(mean) -> tuple[str, str]:
    """Row 6: link 2's mean speed within SPEED_TOLERANCE of 20 rad/s."""
    return (HOLDS if _within(mean, 20.0, SPEED_TOLERANCE) else FAILS,
            f"tolerance {_pct(SPEED_TOLERANCE)}; the paper gives no friction: the twin's link-2 friction (0.18 N m s, "
            "0.4 N m) is chosen for this")


def torque_verdict(amplitude, frequency, disturbance_amplitude, disturbance_frequency) -> tuple[str, str]:
    """Row 7: the torque's dominant line within TORQUE_AMPLITUDE_TOLERANCE (amplitude) and TORQUE_FREQUENCY_TOLERANCE
    (frequency) of the disturbance's."""
    ok = (_within(amplitude, disturbance_amplitude, TORQUE_AMPLITUDE_TOLERANCE)
          and _within(frequency, disturbance_frequency, TORQUE_FREQUENCY_TOLERANCE))
    return (HOLDS if ok else FAILS,
            f"dominant spectral lines compared, tolerance {_pct(TORQUE_AMPLITUDE_TOLERANCE)} on amplitude, "
            f"{_pct(TORQUE_FREQUENCY_TOLERANCE)} on frequency")


def projection_verdict(within) -> tuple[str, str]:
    """Row 8: every logged estimate in its projection set. It holds by construction (the projection step's
    safeguard), so a does-not-hold here means the safeguard is broken."""
    return (HOLDS if within else FAILS,
            "holds by construction: the projection step's safeguard keeps every estimate in its set in discrete time; "
            "checked on the logged estimates, so a failure here would be a broken safeguard")


THEOREM_REASON = ("not comparable whatever the numbers (the verdict is not computed): the proof covers one interval with "
                  "the true coefficients fixed; at every boundary the coefficients change and V can jump (docs/method.md), "
                  "and the loop is sampled, so e stays small but does not converge to zero")


def derivative_verdict(stated, measured, amplitude, frequency, rel=DERIVATIVE_TOLERANCE) -> tuple[str, str]:
    """A stated peak derivative against the measured one, and against the paper's own amplitude and frequency.

    Holds when the measured peak is within ``rel`` of the stated one. Otherwise, if the stated value is not within
    ``rel`` of ``2 pi f A`` (the peak derivative of a sinusoid of the paper's own amplitude and frequency) the paper's
    numbers disagree among themselves and the twin, built to the amplitude and frequency, cannot compare
    (not-comparable); else it does not hold."""
    sine = 2.0 * math.pi * frequency * amplitude
    if _within(measured, stated, rel):
        return HOLDS, f"tolerance {_pct(rel)}"
    if not _within(sine, stated, rel):
        return NA, (f"not reproducible from the paper's own numbers: its amplitude and frequency imply about {sine:.0f} "
                    f"(2 pi f A), more than {_pct(rel)} from {stated:g}; the stated value likely comes from differentiating "
                    "measured (noisy) hardware signals, which the twin does not have")
    return FAILS, f"tolerance {_pct(rel)}; the paper's amplitude and frequency agree with the stated value"


def _row(verdict_reason: tuple[str, str]) -> dict:
    return {"verdict": verdict_reason[0], "reason": verdict_reason[1]}


def evaluate(runs: dict) -> list[dict]:
    """``runs[(scenario, controller)] = (result, metrics)``; returns the claims table."""
    out = []
    # (22) as the paper states it (sgn; tvadapt.experiments._reproduce.VARIANTS), and the built-in designed robust law,
    # whose design chose a boundary layer (22) does not have: reported beside it
    sl_r, sl_rm = runs[("paper-single-link-22", ROBUST)]
    _, sl_bm = runs[("paper-single-link", ROBUST)]
    sl_a, sl_am = runs[("paper-single-link", TAYLOR)]
    # (23)'s coefficients from the plant's own signals (sup|I_hat - I| about the robust law's nominal, sup|dI/dt|,
    # sup|d|): what the paper computes them from, whatever sizes the robust law was given (the built-in one is designed,
    # its sizes with the design's margins: reported beside them)
    from ..controllers._build import effective_gains
    Dr = sl_r.design
    nominal = float(effective_gains(sl_r.scenario, ROBUST).nominal["I"])
    inertia_sl = sl_r.phi_true[:, 0]
    coeffs = (float(np.abs(nominal - inertia_sl).max()), float(np.abs(np.gradient(inertia_sl, sl_r.t)).max()),
              float(np.abs(sl_r.d_true[:, 0]).max()))
    tv_r, tv_a = sl_rm["torque_variation_per_s"][0], sl_am["torque_variation_per_s"][0]
    tv_b = sl_bm["torque_variation_per_s"][0]
    verdict_1, reason_1 = chattering_verdict(coeffs, tv_r, tv_a)
    out.append(dict(
        claim="robust control (22) chatters; its bound is 1.5|ddq_r| + 18.8|dq| + 120",
        notes_row=1,
        where="5.1, Fig. 3",
        paper="U_delta >= 1.5|ddq_r| + 18.8|dq| + 120 (23); significant chattering",
        measured=(f"bounds from the plant's signals: sup|I_hat - I| = {coeffs[0]:.3f}, sup|dI/dt| = {coeffs[1]:.2f}, "
                  f"sup|d| = {coeffs[2]:.1f} (the designed robust law's own, with its margins: {float(Dr.dphi[0]):.3g}, "
                  f"{float(Dr.ddphi[0]):.3g}, {float(Dr.dd[0]):.3g}); (22) switching with sgn: "
                  f"torque variation {tv_r:.3g} N m/s against the Taylor law's {tv_a:.3g} ({tv_r / tv_a:.0f}x), the robust "
                  f"term up to {sl_rm['peak_robust_term'][0]:.0f} N m; the built-in robust law, designed with a boundary "
                  f"layer, {tv_b:.3g} N m/s ({tv_b / tv_a:.0f}x)"),
        verdict=verdict_1,
        reason=reason_1,
    ))
    ratio = tv_r / tv_a
    rob_ratio = sl_rm["peak_robust_term"][0] / sl_am["peak_robust_term"][0]
    verdict_2, reason_2 = smaller_smoother_verdict(ratio, rob_ratio)
    out.append(dict(
        claim="adaptive control (25) needs a far smaller robust term and its torque is much smoother",
        notes_row=2,
        where="5.2, Fig. 5",
        paper="U of (28) much smaller than U_delta; almost no chattering",
        measured=(f"peak robust term {sl_am['peak_robust_term'][0]:.3g} N m vs {sl_rm['peak_robust_term'][0]:.3g} N m "
                  f"({rob_ratio:.0f}x smaller); torque variation {tv_a:.3g} vs {tv_r:.3g} N m/s ({ratio:.0f}x smoother); "
                  f"peak error after {sl_am['settle_time']:g} s {sl_am['peak_error_settled'][0]:.2e} rad vs "
                  f"{sl_rm['peak_error_settled'][0]:.2e} rad"),
        verdict=verdict_2,
        reason=reason_2,
    ))
    cI, cd = 1.5 * (4 * math.pi) ** 2, 120 * (3 * math.pi) ** 2
    b4 = (residue_bound(cI, 0.004, 2), residue_rate_bound(cI, 0.004, 2), residue_bound(cd, 0.004, 2))
    b2 = (residue_bound(cI, 0.002, 2), 0.5 * residue_rate_bound(cI, 0.002, 2), residue_bound(cd, 0.002, 2))
    printed = ("0.002", "0.95", "0.085")
    verdict_28, reason_28 = bounds_28_verdict(printed, b2, b4)
    out.append(dict(
        claim="the robust term (28): U >= 0.002|ddq_r| + 0.95|dq + dq_r| + 0.085 for (t - t0) <= 2 ms",
        notes_row=None,
        where="5.2, (28)",
        paper="0.002, 0.95, 0.085 at T = 2 ms",
        measured=(f"c_I T^2/2, c_I T, c_d T^2/2 = {b4[0]:.4f}, {b4[1]:.3f}, {b4[2]:.4f} at T = 4 ms; at T = 2 ms "
                  f"(with the 1/2 of (26)) {b2[0]:.5f}, {b2[1]:.3f}, {b2[2]:.4f}"),
        verdict=verdict_28,
        reason=reason_28,
    ))
    tl_a, tl_am = runs[("paper-two-link", TAYLOR)]
    pe = tl_am["peak_error_settled"][0]
    pe_all = tl_am["peak_error"][0]
    out.append(dict(
        claim="experiment: link-1 peak tracking error below 0.04 rad",
        notes_row=3,
        where="6.2, Fig. 7",
        paper="peak |e1| < 0.04 rad on the hardware",
        measured=(f"digital twin (resolver, differenced velocity): peak |e1| {pe_all:.2e} rad over the run, "
                  f"{pe:.2e} rad after {tl_am['settle_time']:g} s"),
        **_row(peak_error_verdict(pe_all)),
    ))
    m = tl_a.t >= tl_a.scenario.loop.settle_time
    t, d, inertia = tl_a.t[m], tl_a.d_true[m, 0], tl_a.phi_true[m, 0]
    amp_d, f_d = _dominant(t, d)
    dd = np.abs(np.gradient(tl_a.d_true[:, 0], tl_a.t))[m].max()
    verdict_dd, reason_dd = derivative_verdict(6000.0, float(dd), 120.0, 3.1)
    out.append(dict(
        claim="disturbance ~120 N m at ~3.1 Hz (amplitude and frequency)",
        notes_row=4,
        where="6.2, Fig. 8",
        paper="amplitude about 120 N m, frequency about 3.1 Hz",
        measured=(f"dominant line {amp_d:.1f} N m at {f_d:.2f} Hz; peak |d| {np.abs(d).max():.1f} N m "
                  f"(after {tl_a.scenario.loop.settle_time:g} s)"),
        **_row(disturbance_verdict(float(np.abs(d).max()), f_d)),
    ))
    out.append(dict(
        claim="disturbance ~120 N m at ~3.1 Hz, peak derivative ~6000 N m/s (the derivative)",
        notes_row=4,
        where="6.2, Fig. 8",
        paper="about 6000 N m/s",
        measured=f"{dd:.0f} N m/s (a 120 N m sinusoid at 3.1 Hz has 2 pi f A = {2 * math.pi * 3.1 * 120:.0f} N m/s)",
        verdict=verdict_dd,
        reason=reason_dd,
    ))
    _, f_I = _dominant(t, inertia)
    amp_I = 0.5 * (inertia.max() - inertia.min())
    dI = np.abs(np.gradient(tl_a.phi_true[:, 0], tl_a.t))[m].max()
    verdict_5, reason_5 = inertia_verdict(2 * amp_I, f_I, dI)
    out.append(dict(
        claim="inertia varies 0.23 kg m^2 peak-to-peak at 6.2 Hz, peak derivative ~4.8 kg m^2/s",
        notes_row=5,
        where="6.2, Fig. 8",
        paper="0.23 kg m^2 peak-to-peak, 6.2 Hz, 4.8 kg m^2/s",
        measured=f"{2 * amp_I:.3f} kg m^2 peak-to-peak, {f_I:.2f} Hz, peak derivative {dI:.2f} kg m^2/s",
        verdict=verdict_5,
        reason=reason_5,
    ))
    w2 = float(tl_a.dq[m, 1].mean())
    out.append(dict(
        claim="link 2 settles near 20 rad/s under 4 N m",
        notes_row=6,
        where="6.2, Fig. 7",
        paper="about 20 rad/s (3.1 cycles/s)",
        measured=(f"mean {w2:.2f} rad/s after {tl_a.scenario.loop.settle_time:g} s "
                  f"(ripple {tl_a.dq[m, 1].min():.1f} to {tl_a.dq[m, 1].max():.1f} rad/s)"),
        **_row(speed_verdict(w2)),
    ))
    amp_t, f_t = _dominant(t, tl_a.tau[m, 0])
    out.append(dict(
        claim="link-1 torque has the disturbance's amplitude and frequency",
        notes_row=7,
        where="6.2, Fig. 7",
        paper="almost the same amplitude and frequency as the disturbance; some chattering",
        measured=(f"torque's dominant line {amp_t:.1f} N m at {f_t:.2f} Hz vs the disturbance's {amp_d:.1f} N m at "
                  f"{f_d:.2f} Hz; torque variation {tl_am['torque_variation_per_s'][0]:.3g} N m/s (quantisation chatter)"),
        **_row(torque_verdict(amp_t, f_t, amp_d, f_d)),
    ))
    within = all(runs[(s, TAYLOR)][1]["estimates_within_sets"] for s in ("paper-two-link", "paper-two-link-ideal", "paper-single-link"))
    out.append(dict(
        claim="all estimates stay within the projection sets",
        notes_row=8,
        where="6.2, Fig. 9",
        paper="all estimated parameters within the range of the projection algorithm",
        measured=f"P <= 1 at every sample for every group: {within} (single-link, two-link, two-link ideal)",
        **_row(projection_verdict(within)),
    ))
    lj = sl_am.get("lyapunov", {})
    out.append(dict(
        claim="Theorem 4.1: dV/dt <= -s^T Kv s, so e -> 0 asymptotically",
        notes_row=None,
        where="4, (20)",
        paper="asymptotic convergence of e and de",
        measured=(f"single link: {lj.get('boundaries', 0)} interval boundaries, V jumps up at "
                  f"{100 * lj.get('positive_jump_fraction', 0):.0f}% of them (largest +{lj.get('largest_jump', 0):.2e}); "
                  f"peak error after settling {sl_am['peak_error_settled'][0]:.2e} rad, not zero"),
        verdict=NA,
        reason=THEOREM_REASON,
    ))
    return out


def to_markdown(claims: list[dict]) -> str:
    lines = ["# The paper's claims, checked", "",
             "Measured by `tvadapt reproduce`. *row*: the claim's row in the paper's list of claims "
             "(tvadapt's docs/corrections.md); '-' for the further claims checked here.", "",
             "| # | row | claim | where | paper | measured | verdict | reason |", "|---|---|---|---|---|---|---|---|"]
    for i, c in enumerate(claims, 1):
        row = "-" if c.get("notes_row") is None else str(c["notes_row"])
        cells = [str(i), row, c["claim"], c["where"], c["paper"], c["measured"], f"**{c['verdict']}**", c.get("reason", "")]
        lines.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + " |")
    return "\n".join(lines) + "\n"
