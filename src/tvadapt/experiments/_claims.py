"""The paper's claims, each checked against what tvadapt measured.

One entry per claim: ``claim``, ``where`` (section, figure), ``paper`` (what it says),
``measured``, ``verdict`` in {holds, does-not-hold, not-comparable}, ``reason``, and
``notes_row``: the row of the paper's claims list (docs/corrections.md) that the entry
checks (row 4, the disturbance, is checked in two entries: its amplitude and frequency, and its
derivative), or null for the two further claims checked here ((28)'s numbers, Theorem 4.1). Verdicts compare with a
stated tolerance; where the twin cannot measure what the paper measured it says why.
"""

from __future__ import annotations

import math

import numpy as np

from ..equations._taylor import residue_bound, residue_rate_bound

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


DERIVATIVE_TOLERANCE = 0.1  # relative, as for the disturbance's amplitude and frequency


def derivative_verdict(stated, measured, amplitude, frequency, rel=DERIVATIVE_TOLERANCE) -> tuple[str, str]:
    """A stated peak derivative against the measured one, and against the paper's own amplitude and frequency.

    Holds when the measured peak is within ``rel`` of the stated one. Otherwise, if the stated value is not within
    ``rel`` of ``2 pi f A`` (the peak derivative of a sinusoid of the paper's own amplitude and frequency) the paper's
    numbers disagree among themselves and the twin, built to the amplitude and frequency, cannot compare
    (not-comparable); else it does not hold."""
    sine = 2.0 * math.pi * frequency * amplitude
    if _within(measured, stated, rel):
        return HOLDS, f"tolerance {rel:.0%}"
    if not _within(sine, stated, rel):
        return NA, (f"not reproducible from the paper's own numbers: its amplitude and frequency imply about {sine:.0f} "
                    f"(2 pi f A), more than {rel:.0%} from {stated:g}; the stated value likely comes from differentiating "
                    "measured (noisy) hardware signals, which the twin does not have")
    return FAILS, f"tolerance {rel:.0%}; the paper's amplitude and frequency agree with the stated value"


def evaluate(runs: dict) -> list[dict]:
    """``runs[(scenario, controller)] = (result, metrics)``; returns the claims table."""
    out = []
    # (22) as the paper states it (sgn; tvadapt.experiments._reproduce.VARIANTS), and the built-in designed robust law,
    # whose design chose a boundary layer (22) does not have: reported beside it
    sl_r, sl_rm = runs[("paper-single-link-22", "robust")]
    _, sl_bm = runs[("paper-single-link", "robust")]
    sl_a, sl_am = runs[("paper-single-link", "taylor-adaptive")]
    # (23)'s coefficients from the plant's own signals (sup|I_hat - I| about the robust law's nominal, sup|dI/dt|,
    # sup|d|): what the paper computes them from, whatever sizes the robust law was given (the built-in one is designed,
    # its sizes with the design's margins: reported beside them)
    from ..controllers._build import effective_gains
    Dr = sl_r.design
    nominal = float(effective_gains(sl_r.scenario, "robust").nominal["I"])
    inertia_sl = sl_r.phi_true[:, 0]
    coeffs = (float(np.abs(nominal - inertia_sl).max()), float(np.abs(np.gradient(inertia_sl, sl_r.t)).max()),
              float(np.abs(sl_r.d_true[:, 0]).max()))
    ok = _within(coeffs[0], 1.5, 0.01) and _within(coeffs[1], 18.8, 0.01) and _within(coeffs[2], 120, 0.01)
    tv_r, tv_a = sl_rm["torque_variation_per_s"][0], sl_am["torque_variation_per_s"][0]
    tv_b = sl_bm["torque_variation_per_s"][0]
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
        verdict=HOLDS if ok and tv_r > 50 * tv_a else FAILS,
        reason=("tolerance 1% on each coefficient; 'significant chattering' read as a torque variation at least 50x "
                "the adaptive law's; (22) as stated (sgn, the variant paper-single-link-22: the built-in designed "
                "gains with the boundary layer its design chose removed) against the built-in Taylor law; tvadapt's "
                "n-DOF robust law weighs sup|dI/dt| by 1/2 |dq + dq_r| (from V = 1/2 s^T M s) where (22) uses |dq|: "
                "the same along the trajectory"),
    ))
    ratio = tv_r / tv_a
    rob_ratio = sl_rm["peak_robust_term"][0] / sl_am["peak_robust_term"][0]
    out.append(dict(
        claim="adaptive control (25) needs a far smaller robust term and its torque is much smoother",
        notes_row=2,
        where="5.2, Fig. 5",
        paper="U of (28) much smaller than U_delta; almost no chattering",
        measured=(f"peak robust term {sl_am['peak_robust_term'][0]:.3g} N m vs {sl_rm['peak_robust_term'][0]:.3g} N m "
                  f"({rob_ratio:.0f}x smaller); torque variation {tv_a:.3g} vs {tv_r:.3g} N m/s ({ratio:.0f}x smoother); "
                  f"peak error after {sl_am['settle_time']:g} s {sl_am['peak_error_settled'][0]:.2e} rad vs "
                  f"{sl_rm['peak_error_settled'][0]:.2e} rad"),
        verdict=HOLDS if ratio >= 50 and rob_ratio >= 50 else FAILS,
        reason="'far smaller' and 'much smoother' read as at least 50x; (22) as stated (sgn: paper-single-link-22)",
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
    tl_a, tl_am = runs[("paper-two-link", "taylor-adaptive")]
    pe = tl_am["peak_error_settled"][0]
    pe_all = tl_am["peak_error"][0]
    out.append(dict(
        claim="experiment: link-1 peak tracking error below 0.04 rad",
        notes_row=3,
        where="6.2, Fig. 7",
        paper="peak |e1| < 0.04 rad on the hardware",
        measured=(f"digital twin (resolver, differenced velocity): peak |e1| {pe_all:.2e} rad over the run, "
                  f"{pe:.2e} rad after {tl_am['settle_time']:g} s"),
        verdict=HOLDS if pe_all < 0.04 else FAILS,
        reason="a twin, not the hardware: unmodelled effects (resolver noise beyond quantisation, motor dynamics) are absent, so it is far below",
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
        verdict=HOLDS if _within(float(np.abs(d).max()), 120, 0.1) and _within(f_d, 3.1, 0.1) else FAILS,
        reason="amplitude read as peak |d| (the signal is periodic, not a pure sinusoid); tolerance 10%",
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
    ok = _within(2 * amp_I, 0.23, 0.1) and _within(f_I, 6.2, 0.1) and _within(dI, 4.8, 0.1)
    out.append(dict(
        claim="inertia varies 0.23 kg m^2 peak-to-peak at 6.2 Hz, peak derivative ~4.8 kg m^2/s",
        notes_row=5,
        where="6.2, Fig. 8",
        paper="0.23 kg m^2 peak-to-peak, 6.2 Hz, 4.8 kg m^2/s",
        measured=f"{2 * amp_I:.3f} kg m^2 peak-to-peak, {f_I:.2f} Hz, peak derivative {dI:.2f} kg m^2/s",
        verdict=HOLDS if ok else FAILS,
        reason="tolerance 10%; (34) gives peak-to-peak p3^2/p2 = 0.225 exactly",
    ))
    w2 = float(tl_a.dq[m, 1].mean())
    out.append(dict(
        claim="link 2 settles near 20 rad/s under 4 N m",
        notes_row=6,
        where="6.2, Fig. 7",
        paper="about 20 rad/s (3.1 cycles/s)",
        measured=(f"mean {w2:.2f} rad/s after {tl_a.scenario.loop.settle_time:g} s "
                  f"(ripple {tl_a.dq[m, 1].min():.1f} to {tl_a.dq[m, 1].max():.1f} rad/s)"),
        verdict=HOLDS if _within(w2, 20, 0.05) else FAILS,
        reason="tolerance 5%; the paper gives no friction: the twin's link-2 friction (0.18 N m s, 0.4 N m) is chosen for this",
    ))
    amp_t, f_t = _dominant(t, tl_a.tau[m, 0])
    out.append(dict(
        claim="link-1 torque has the disturbance's amplitude and frequency",
        notes_row=7,
        where="6.2, Fig. 7",
        paper="almost the same amplitude and frequency as the disturbance; some chattering",
        measured=(f"torque's dominant line {amp_t:.1f} N m at {f_t:.2f} Hz vs the disturbance's {amp_d:.1f} N m at "
                  f"{f_d:.2f} Hz; torque variation {tl_am['torque_variation_per_s'][0]:.3g} N m/s (quantisation chatter)"),
        verdict=HOLDS if _within(amp_t, amp_d, 0.15) and _within(f_t, f_d, 0.05) else FAILS,
        reason="dominant spectral lines compared, tolerance 15% on amplitude, 5% on frequency",
    ))
    within = all(runs[(s, "taylor-adaptive")][1]["estimates_within_sets"] for s in ("paper-two-link", "paper-two-link-ideal", "paper-single-link"))
    out.append(dict(
        claim="all estimates stay within the projection sets",
        notes_row=8,
        where="6.2, Fig. 9",
        paper="all estimated parameters within the range of the projection algorithm",
        measured=f"P <= 1 at every sample for every group: {within} (single-link, two-link, two-link ideal)",
        verdict=HOLDS if within else FAILS,
        reason="guaranteed in discrete time by the projection step's safeguard, and checked on the logged estimates",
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
        reason=("the proof covers one interval with the true coefficients fixed; at every boundary the coefficients "
                "change and V can jump (docs/method.md), and the loop is sampled, so e stays small but does not converge to zero"),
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
