"""Figures of a run (matplotlib, object API only: nothing touches pyplot's global state).

Every function returns a :class:`matplotlib.figure.Figure` and, when ``path`` is given, also
writes it there as a PNG (atomically, at :data:`DPI`). The ``figure_*`` functions redraw the
paper's figures from a :class:`~tvadapt.simulation._result.Result`:

=================================  ==========================================================
``figure_states``                  Fig. 1 (robust), Fig. 4 (adaptive): q, dq and e, one link
``figure_parameters``              Fig. 2: the time-varying I(t) and d(t) (and the estimates)
``figure_torque``                  Fig. 3 (robust), Fig. 5 (adaptive): control effort + zoom
``figure_two_link``                Fig. 7: e (link 1), dq (both links), tau (both links)
``figure_computed_I_d``            Fig. 8: I(t) and d(t) seen by link 1 of the two-link arm
``figure_estimates``               Fig. 9: theta by group, d_hat vs d, I_hat vs I
``figure_comparison``              controllers side by side on one scenario
``figure_controller_bars``         peak settled error and torque variation per controller
=================================  ==========================================================

Colours: one per controller (:data:`CONTROLLER_COLOURS`); true and desired signals are black.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import _palette
from ._mpl import require

require("tvadapt.output._figures")
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402 - after the guard
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import LogLocator  # noqa: E402

__all__ = ["CONTROLLER_COLOURS", "DPI", "controller_colour", "figure_comparison", "figure_computed_I_d",
           "figure_controller_bars", "figure_estimates", "figure_parameters", "figure_states", "figure_torque",
           "figure_two_link", "plot_result"]

DPI = 130

CONTROLLER_COLOURS = _palette.COLOURS  # each controller's colour, as its Family states it (tvadapt._palette)
_EXTRA_COLOURS = ("#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")
TRUE_COLOUR = "black"
ZOOM_COLOUR = "#f2c14e"
ZOOM_EDGE = "#b07d00"
SETTLE_COLOUR = "0.85"
_TIME = "time $t$ (s)"


def _paper_figure(controller: str, kind: str) -> str | None:
    """The paper's figure that a figure of ``kind`` redraws for ``controller`` (its Family's ``paper_figures``)."""
    return _palette.PAPER_FIGURES.get(controller, {}).get(kind)


_RC = {
    "font.size": 9.0,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.0,
    "legend.fontsize": 8.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.framealpha": 0.85,
    "legend.borderaxespad": 0.3,
    "axes.formatter.limits": (-3, 5),
    "axes.formatter.use_mathtext": True,
}


# ---------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------

def controller_colour(name: str) -> str:
    """The colour of controller ``name``: its Family's, or (a family without one) a spare colour chosen by its name."""
    if name in CONTROLLER_COLOURS:
        return CONTROLLER_COLOURS[name]
    return _EXTRA_COLOURS[sum(map(ord, str(name))) % len(_EXTRA_COLOURS)]


def _figure(figsize) -> Figure:
    """A Figure with its own Agg canvas and constrained layout, not registered with pyplot."""
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    fig.get_layout_engine().set(h_pad=0.04, w_pad=0.04, hspace=0.03, wspace=0.03)  # type: ignore[union-attr, call-arg]  # constrained
    return fig


class _Style:
    """``with _Style():`` applies the module's rc settings while axes and artists are created."""

    def __enter__(self):
        import matplotlib

        self._ctx = matplotlib.rc_context(_RC)
        self._ctx.__enter__()
        return self

    def __exit__(self, *exc):
        return self._ctx.__exit__(*exc)


def _save(fig: Figure, path) -> Figure:
    if path is not None:
        from .._files import write_atomic

        write_atomic(Path(path), lambda tmp: fig.savefig(tmp, dpi=DPI, format="png"))
    return fig


def _link(j: int) -> str:
    return f"link {j + 1}"


def _error_scale(*arrays) -> tuple[float, str]:
    """(factor, unit) so that factor * e reads in rad, mrad or µrad without an exponent."""
    peak = max((float(np.nanmax(np.abs(a))) for a in arrays if a is not None and np.size(a)), default=0.0)
    if not np.isfinite(peak) or peak == 0.0 or peak >= 0.1:
        return 1.0, "rad"
    if peak >= 1e-4:
        return 1e3, "mrad"
    return 1e6, "µrad"


def _fmt_error(x: float) -> str:
    f, u = _error_scale(np.array([x]))
    return f"{x * f:.3g} {u}"


def _window(result, width: float, start: float | None = None) -> tuple[float, float]:
    """A zoom window of ``width`` s: from ``start``, default settle_time, kept inside the run."""
    t = result.t
    t_end = float(t[-1]) if t.size else width
    t_beg = float(t[0]) if t.size else 0.0
    a = float(result.scenario.loop.settle_time) if start is None else float(start)
    if a + width > t_end:
        a = t_end - width
    a = max(a, t_beg)
    return a, min(a + width, max(t_end, a + 1e-9))


def _mask(t, window):
    a, b = window
    m = (t >= a - 1e-12) & (t <= b + 1e-12)
    return m if m.any() else np.ones_like(t, dtype=bool)


def _shade_zoom(ax, window, label=True):
    """Mark the zoom window: translucent, edged and above the data so it shows through dense traces.

    Not drawn when the window covers (nearly) all of the plotted data: a short run.
    """
    x0, x1 = ax.dataLim.intervalx
    if np.isfinite(x1 - x0) and window[1] - window[0] >= 0.9 * (x1 - x0):
        return
    ax.axvspan(*window, facecolor=ZOOM_COLOUR, alpha=0.35, edgecolor=ZOOM_EDGE, lw=1.0, zorder=3,
               label="zoom window" if label else None)


def _shade_settle(ax, result, label=False):
    s = float(result.scenario.loop.settle_time)
    if result.t.size and s > result.t[0]:
        ax.axvspan(result.t[0], min(s, result.t[-1]), color=SETTLE_COLOUR, alpha=0.5, lw=0, zorder=0,
                   label="before settle time" if label else None)


def _time_axis(ax, result, label=True):
    if result.t.size > 1:
        ax.set_xlim(result.t[0], result.t[-1])
    if label:
        ax.set_xlabel(_TIME)


def _headroom(ax, frac=0.25):
    """Extend the y-range upward so a legend in the upper corner does not sit on the curves."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + frac * (hi - lo))


def _legend(ax, headroom=0.0, **kw):
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        kw.setdefault("loc", "upper right")
        ax.legend(**kw)
        if headroom:
            _headroom(ax, headroom)


def _estimates_something(result, prefix: str) -> bool:
    """Whether any estimate whose name starts with ``prefix`` ("k", "l", "friction") adapts."""
    D = result.design
    return any(n.startswith(prefix) and g > 0 for n, g in zip(D.theta_names, D.gamma, strict=True))


def _per_s(order: int) -> str:
    return "" if order == 0 else "/s" if order == 1 else f"/s$^{order}$"


def _param_unit(order: int = 0) -> str:
    """Units of a design-model parameter (the built-in ones are all inertias) and of its order-i coefficient."""
    return "kg m$^2$" + _per_s(order)


def _dist_unit(order: int) -> str:
    return "N m" + _per_s(order)


def _sym(name: str, hat: bool = False) -> str:
    """Mathtext symbol of a parameter name: "I" -> $I$, "p1" -> $p_1$ (with a hat if asked)."""
    head = name.rstrip("0123456789")
    sub = name[len(head):]
    body = rf"\hat{{{head}}}" if hat else head
    return f"${body}_{{{sub}}}$" if sub else f"${body}$"


def _is_inertia(result) -> bool:
    return tuple(result.design.model.parameter_names) == ("I",)


def _short_metrics(result) -> dict:
    """Peak |e| for t >= settle_time and torque variation per second of the controlled joints."""
    D = result.design
    settle = float(result.scenario.loop.settle_time)
    m = result.t >= settle
    e = result.e
    peak = np.abs(e[m]).max(axis=0) if m.any() else np.full(e.shape[1], np.nan)
    if result.t.shape[0] > 1:
        dur = max(float(result.t[-1] - result.t[0]), D.Ts)
        tv = np.abs(np.diff(result.tau[:, D.joints], axis=0)).sum(axis=0) / dur
    else:
        tv = np.zeros(len(D.joints))
    return {"peak_error_settled": peak, "torque_variation_per_s": tv}


def _fmt_list(values, fmt) -> str:
    return ", ".join(fmt(float(v)) for v in values)


def _fmt_tv(x: float) -> str:
    return f"{x:,.0f} N m/s" if x >= 100 else f"{x:.3g} N m/s"


# ---------------------------------------------------------------------------------------
# summary
# ---------------------------------------------------------------------------------------

def plot_result(result, path=None) -> Figure:
    """Summary of a run: tracking error, torque, I_hat vs I, d_hat vs d, estimates, V.

    Panels (two columns, shared time axis): tracking error per controlled link; applied torque
    per plant link; the estimated parameter function phi_hat against phi_true; the estimated
    disturbance d_hat against d_true; the adapted estimates normalised to their projection
    sets, (theta - centre) / half_width (only if the controller adapts); the Lyapunov
    function V (18) (if present).
    """
    D = result.design
    c = controller_colour(result.controller)
    panels = ["e", "tau", "phi", "d"]
    if D.adapts:
        panels.append("theta")
    if result.V is not None:
        panels.append("V")
    rows = (len(panels) + 1) // 2
    controlled = {int(j) for j in D.joints}
    met = _short_metrics(result)
    with _Style():
        fig = _figure((11.0, 2.5 * rows + 0.7))
        axs = fig.subplots(rows, 2, sharex=True, squeeze=False)
        flat = [axs[i % rows, i // rows] for i in range(2 * rows)]  # fill column by column
        for ax in flat[len(panels):]:
            ax.remove()
        for name, ax in zip(panels, flat, strict=False):
            if name == "e":
                f, u = _error_scale(result.e)
                _shade_settle(ax, result, label=True)
                for a, j in enumerate(D.joints):
                    ax.plot(result.t, f * result.e[:, a], color=c, lw=0.8, ls=("-", "--", ":")[a % 3],
                            label=f"{_link(j)}: peak $|e|$ after settle {_fmt_error(met['peak_error_settled'][a])}")
                ax.set_ylabel(f"$e = q - q_d$ ({u})")
                ax.set_title("Tracking error")
                _legend(ax, headroom=0.3, ncol=2)
            elif name == "tau":
                for j in range(result.tau.shape[1]):
                    ax.plot(result.t, result.tau[:, j], lw=0.7, color=c if j in controlled else "0.45",
                            label=_link(j) + ("" if j in controlled else " (open loop)"))
                ax.set_ylabel(r"$\tau$ (N m)")
                ax.set_title("Applied torque")
                _legend(ax, headroom=0.2, ncol=2)
            elif name == "phi":
                est = _estimates_something(result, "k")
                for k, pn in enumerate(D.model.parameter_names):
                    ax.plot(result.t, result.phi_hat[:, k], color=c, lw=1.3, alpha=0.75,
                            label=("estimated " if est else "nominal ") + _sym(pn, hat=True))
                    if result.phi_true is not None:
                        ax.plot(result.t, result.phi_true[:, k], color=TRUE_COLOUR, lw=0.7, label=f"true {_sym(pn)}")
                ax.set_ylabel(("moment of inertia" if _is_inertia(result) else "parameters") + f" ({_param_unit()})")
                ax.set_title("Design-model parameters")
                _legend(ax, headroom=0.3, ncol=2)
            elif name == "d":
                est = _estimates_something(result, "l")
                for a, j in enumerate(D.joints):
                    if est:
                        ax.plot(result.t, result.d_hat[:, a], color=c, lw=1.3, alpha=0.75,
                                label=rf"estimated $\hat{{d}}$, {_link(j)}")
                    if result.d_true is not None:
                        ax.plot(result.t, result.d_true[:, a], color=TRUE_COLOUR, lw=0.7, label=f"true $d$, {_link(j)}")
                ax.set_ylabel("$d$ (N m)")
                ax.set_title("Disturbance" + ("" if est else " (not estimated)"))
                _legend(ax, headroom=0.3, ncol=2)
            elif name == "theta":
                adapt = np.flatnonzero(D.gamma > 0)
                for k in adapt.tolist():
                    z = (result.theta[:, k] - D.centre[k]) / D.half_width[k]
                    ax.plot(result.t, z, lw=0.7, label=D.theta_names[k])
                for s in (1.0, -1.0):
                    ax.axhline(s, color="0.4", lw=0.8, ls="--")
                ax.set_ylim(-1.2, 1.95)
                ax.set_yticks([-1, -0.5, 0, 0.5, 1])
                ax.set_ylabel(r"$(\hat{\theta} - $centre$)\,/\,$half-width")
                ax.set_title("Adapted estimates in their projection sets (edges dashed)")
                ax.legend(loc="upper center", ncol=min(4, len(adapt)), fontsize=7)
            elif name == "V":
                ax.plot(result.t, result.V, color=c, lw=0.8)
                ax.set_ylabel("$V$")
                ax.set_title("Lyapunov function $V$ (18)")
            _time_axis(ax, result, label=False)
        for col in range(2):
            col_axes = [ax for i, ax in enumerate(flat[:len(panels)]) if i // rows == col]
            if col_axes:
                col_axes[-1].set_xlabel(_TIME)
                col_axes[-1].xaxis.set_tick_params(labelbottom=True)
        status = "" if result.status == "ok" else f" — {result.status.upper()}: {result.message}"
        if result.status != "ok":
            _drop_overflow(fig)
        fig.suptitle(f"{result.scenario.name}: {result.controller}{status}", fontweight="bold")
    return _save(fig, path)


DRAWN_LIMIT = 1e30  # a diverged run's samples beyond this magnitude are not drawn: matplotlib cannot place ticks near 1e308


def _drop_overflow(fig: Figure) -> None:
    """A run that stopped (diverged, say) grows its records toward the float limits before they turn non-finite:
    every line's samples beyond :data:`DRAWN_LIMIT` (or non-finite) left out, each axis rescaled to what remains."""
    for ax in fig.axes:
        changed = False
        for line in ax.get_lines():
            y = np.asarray(line.get_ydata(), dtype=float)
            bad = ~(np.abs(y) <= DRAWN_LIMIT)
            if bad.any():
                line.set_ydata(np.where(bad, np.nan, y))
                changed = True
        if changed:  # limits a panel set from its data (the error's, say) were set from the overflow too
            ax.set_autoscaley_on(True)
            ax.relim()
            ax.autoscale_view(scalex=False)


# ---------------------------------------------------------------------------------------
# the paper's figures
# ---------------------------------------------------------------------------------------

def figure_states(result, path=None, title=None) -> Figure:
    """Angular position, velocity and tracking error (cf. paper Fig. 1 robust, Fig. 4 adaptive).

    Three stacked panels for the controlled links: q against q_d, dq against dq_d, e = q - q_d.
    """
    D = result.design
    c = controller_colour(result.controller)
    if title is None:
        ref = _paper_figure(result.controller, "states")
        title = (f"Angular position, velocity and tracking error — {result.controller}"
                 + (f" (cf. paper {ref})" if ref else ""))
    many = len(D.joints) > 1
    met = _short_metrics(result)
    f, u = _error_scale(result.e)
    with _Style():
        fig = _figure((8.0, 7.2))
        axs = fig.subplots(3, 1, sharex=True)
        for a, j in enumerate(D.joints):
            ls = ("-", "--", ":")[a % 3]
            sfx = f", {_link(j)}" if many else ""
            axs[0].plot(result.t, result.q[:, j], color=c, lw=1.4, ls=ls, alpha=0.8, label=f"actual $q${sfx}")
            axs[0].plot(result.t, result.qd[:, a], color=TRUE_COLOUR, lw=0.9, ls=(0, (4, 3)),
                        label=f"desired $q_d${sfx}")
            axs[1].plot(result.t, result.dq[:, j], color=c, lw=1.4, ls=ls, alpha=0.8, label=rf"actual $\dot{{q}}${sfx}")
            axs[1].plot(result.t, result.dqd[:, a], color=TRUE_COLOUR, lw=0.9, ls=(0, (4, 3)),
                        label=rf"desired $\dot{{q}}_d${sfx}")
        _shade_settle(axs[2], result, label=True)
        for a, j in enumerate(D.joints):
            axs[2].plot(result.t, f * result.e[:, a], color=c, lw=0.8, ls=("-", "--", ":")[a % 3],
                        label=(f"{_link(j)}: " if many else "") + "peak $|e|$ after settle "
                        + _fmt_error(met["peak_error_settled"][a]))
        axs[0].set_ylabel("position $q$ (rad)")
        axs[1].set_ylabel(r"velocity $\dot{q}$ (rad/s)")
        axs[2].set_ylabel(f"tracking error $e$ ({u})")
        axs[0].set_title("Angular position")
        axs[1].set_title("Angular velocity")
        axs[2].set_title("Tracking error $e = q - q_d$")
        for ax in axs:
            _time_axis(ax, result, label=False)
            _legend(ax, headroom=0.25, ncol=2)
        axs[2].set_xlabel(_TIME)
        fig.suptitle(title, fontweight="bold")
    return _save(fig, path)


def figure_parameters(result, path=None, title=None) -> Figure:
    """Time-varying moment of inertia and disturbance (cf. paper Fig. 2).

    Two panels: phi_true (I(t)) and d_true (d(t)); the adaptive estimates phi_hat and d_hat are
    overlaid when the controller adapts them (the nominal I_hat of a fixed controller is dotted).
    """
    D = result.design
    c = controller_colour(result.controller)
    adapt_phi = _estimates_something(result, "k")
    adapt_d = _estimates_something(result, "l")
    if title is None:
        title = "Time-varying moment of inertia and disturbance (cf. paper Fig. 2)"
    with _Style():
        fig = _figure((8.0, 5.6))
        axs = fig.subplots(2, 1, sharex=True)
        for k, pn in enumerate(D.model.parameter_names):
            if adapt_phi:
                axs[0].plot(result.t, result.phi_hat[:, k], color=c, lw=1.4, alpha=0.75,
                            label=f"estimated {_sym(pn, hat=True)}$(t)$, {result.controller}")
            else:
                axs[0].plot(result.t, result.phi_hat[:, k], color=c, lw=1.2, ls=":",
                            label=f"nominal {_sym(pn, hat=True)} = {result.phi_hat[0, k]:.3g}, {result.controller}")
            if result.phi_true is not None:
                axs[0].plot(result.t, result.phi_true[:, k], color=TRUE_COLOUR, lw=0.9, label=f"true {_sym(pn)}$(t)$")
        for a, j in enumerate(D.joints):
            sfx = f", {_link(j)}" if len(D.joints) > 1 else ""
            if adapt_d:
                axs[1].plot(result.t, result.d_hat[:, a], color=c, lw=1.4, alpha=0.75,
                            label=rf"estimated $\hat{{d}}(t)${sfx}, {result.controller}")
            if result.d_true is not None:
                axs[1].plot(result.t, result.d_true[:, a], color=TRUE_COLOUR, lw=0.9, label=f"true $d(t)${sfx}")
        inertia = _is_inertia(result)
        axs[0].set_ylabel(("moment of inertia $I$" if inertia else "parameters") + f" ({_param_unit()})")
        axs[1].set_ylabel("disturbance $d$ (N m)")
        axs[0].set_title("Moment of inertia" if inertia else "Design-model parameters")
        axs[1].set_title("Disturbance")
        for ax in axs:
            _time_axis(ax, result, label=False)
            _legend(ax, headroom=0.28, ncol=2)
        axs[1].set_xlabel(_TIME)
        fig.suptitle(title, fontweight="bold")
    return _save(fig, path)


def figure_torque(result, path=None, title=None, zoom=None, zoom_width=0.2) -> Figure:
    """Control effort (cf. paper Fig. 3 robust, Fig. 5 adaptive), with a zoom on ``zoom_width`` s.

    Top: applied torque of the controlled links over the run (the zoom window shaded, the
    torque limits dashed if any); bottom: the same on the window starting at ``zoom`` (default
    the settle time), one dot per sample, where the chattering of a switching controller, or
    its absence, shows.
    """
    D = result.design
    c = controller_colour(result.controller)
    win = _window(result, zoom_width, zoom)
    if title is None:
        ref = _paper_figure(result.controller, "torque")
        title = f"Control effort — {result.controller}" + (f" (cf. paper {ref})" if ref else "")
    limits = result.scenario.loop.torque_limit
    met = _short_metrics(result)
    m = _mask(result.t, win)
    with _Style():
        fig = _figure((8.0, 5.8))
        axs = fig.subplots(2, 1)
        for a, j in enumerate(D.joints):
            lab = f"{_link(j)}, {result.controller}" if len(D.joints) > 1 else result.controller
            axs[0].plot(result.t, result.tau[:, j], color=c, lw=0.6, label=lab)
            axs[1].plot(result.t[m], result.tau[m, j], color=c, lw=1.0, marker=".", ms=2.5,
                        label=f"{lab}: torque variation {_fmt_tv(met['torque_variation_per_s'][a])}")
        _shade_zoom(axs[0], win)
        if limits:
            for ax in axs:
                for a, j in enumerate(D.joints):
                    for s in (1, -1):
                        ax.axhline(s * limits[j], color="0.35", lw=0.8, ls="--",
                                   label=f"torque limit ±{limits[j]:g} N m" if (s == 1 and a == 0) else None)
        _time_axis(axs[0], result)
        axs[1].set_xlim(*win)
        axs[1].set_xlabel(_TIME)
        for ax in axs:
            ax.set_ylabel(r"torque $\tau$ (N m)")
        axs[0].set_title("Applied torque, whole run")
        axs[1].set_title(f"Zoom {win[0]:.3g}–{win[1]:.3g} s (one dot per {D.Ts * 1e3:.3g} ms sample)")
        _legend(axs[0], headroom=0.22, ncol=3)
        _legend(axs[1], headroom=0.22, ncol=2)
        fig.suptitle(title, fontweight="bold")
    return _save(fig, path)


def figure_two_link(result, path=None, title=None) -> Figure:
    """Tracking error (link 1), angular velocity (both links) and control effort (both links), cf. paper Fig. 7.

    Top row, full width: the tracking error of the controlled link(s); then one column per
    plant link: its velocity (with dq_d for a controlled link) and its applied torque.
    Axes: 1 + 2 n for n plant links.
    """
    D = result.design
    c = controller_colour(result.controller)
    n = result.q.shape[1]
    controlled = {int(j): a for a, j in enumerate(D.joints)}
    if title is None:
        title = (f"Two-link arm: tracking error, velocities and control effort — {result.controller}"
                 " (cf. paper Fig. 7)")
    met = _short_metrics(result)
    limits = result.scenario.loop.torque_limit
    f, u = _error_scale(result.e)
    with _Style():
        fig = _figure((4.6 * n + 1.0, 7.6))
        mosaic = [["e"] * n, [f"v{j}" for j in range(n)], [f"u{j}" for j in range(n)]]
        axd = fig.subplot_mosaic(mosaic, sharex=True)  # type: ignore[arg-type]  # a list of rows of labels
        ax = axd["e"]
        _shade_settle(ax, result, label=True)
        for a, j in enumerate(D.joints):
            ax.plot(result.t, f * result.e[:, a], color=c, lw=0.7,
                    label=f"{_link(j)}: peak $|e|$ after settle {_fmt_error(met['peak_error_settled'][a])}")
        ax.set_ylabel(f"$e = q - q_d$ ({u})")
        ax.set_title(f"Tracking error ({', '.join(_link(j) for j in D.joints)})")
        _legend(ax, headroom=0.25, ncol=2)
        _time_axis(ax, result, label=False)
        for j in range(n):
            av, au = axd[f"v{j}"], axd[f"u{j}"]
            on = j in controlled
            col = c if on else "0.3"
            av.plot(result.t, result.dq[:, j], color=col, lw=1.2 if on else 0.9, alpha=0.85 if on else 1.0,
                    label=rf"actual $\dot{{q}}_{j + 1}$")
            if on:
                av.plot(result.t, result.dqd[:, controlled[j]], color=TRUE_COLOUR, lw=0.8, ls=(0, (4, 3)),
                        label=rf"desired $\dot{{q}}_{{d{j + 1}}}$")
            tau = result.tau[:, j]
            constant = tau.size > 0 and np.ptp(tau) < 1e-9
            au.plot(result.t, tau, color=col, lw=0.6 if not constant else 1.2,
                    label=rf"$\tau_{j + 1}$ = {tau[0]:g} N m (constant)" if constant else rf"$\tau_{j + 1}$")
            kind = "controlled" if on else "open loop"
            av.set_title(f"Angular velocity, {_link(j)} ({kind})")
            au.set_title(f"Control effort, {_link(j)} ({kind})")
            av.set_ylabel(rf"$\dot{{q}}_{j + 1}$ (rad/s)")
            au.set_ylabel(rf"$\tau_{j + 1}$ (N m)")
            if limits and tau.size and np.abs(tau).max() >= 0.5 * limits[j]:
                for s in (1, -1):
                    au.axhline(s * limits[j], color="0.35", lw=0.8, ls="--",
                               label=f"torque limit ±{limits[j]:g} N m" if s == 1 else None)
            if constant:  # give a constant torque a readable range
                v, h = float(tau[0]), max(1.0, 0.5 * abs(float(tau[0])))
                au.set_ylim(v - h, v + h)
            _legend(av, headroom=0.25 if on else 0.0, ncol=2, loc="upper right" if on else "lower right")
            _legend(au, headroom=0.15 if not constant else 0.0, ncol=2)
            _time_axis(av, result, label=False)
            _time_axis(au, result)
        fig.suptitle(title, fontweight="bold")
    return _save(fig, path)


def figure_computed_I_d(result, path=None, title=None, zoom=None, zoom_width=1.0) -> Figure:
    """Computed I(t) and d(t) of the two-link run (cf. paper Fig. 8), with a zoom on ``zoom_width`` s.

    A 2 x 2 grid: left the whole run, right the window starting at ``zoom`` (default the
    settle time, once link 2 is up to speed); top I(t) = phi_true, bottom d(t) = d_true.
    """
    D = result.design
    if title is None:
        title = "Computed moment of inertia $I(t)$ and disturbance $d(t)$ seen by link 1 (cf. paper Fig. 8)"
    win = _window(result, zoom_width, zoom)
    m = _mask(result.t, win)
    names = D.model.parameter_names
    inertia = _is_inertia(result)
    with _Style():
        fig = _figure((10.5, 5.8))
        axs = fig.subplots(2, 2, sharex="col", width_ratios=[1.6, 1.0])
        for col, mm in enumerate((slice(None), m)):
            t = result.t[mm]
            lw = 0.7 if col == 0 else 1.2
            ax = axs[0, col]
            if result.phi_true is not None:
                for k, pn in enumerate(names):
                    ax.plot(t, result.phi_true[mm, k], color=("black", "0.4", "0.6")[k % 3], lw=lw,
                            label=f"{_sym(pn)}$(t)$")
            else:
                ax.text(0.5, 0.5, "true parameters not available", transform=ax.transAxes, ha="center")
            ax = axs[1, col]
            if result.d_true is not None:
                for a, j in enumerate(D.joints):
                    ax.plot(t, result.d_true[mm, a], color=("black", "0.4", "0.6")[a % 3], lw=lw,
                            label=f"$d(t)$, {_link(j)}")
            else:
                ax.text(0.5, 0.5, "true disturbance not available", transform=ax.transAxes, ha="center")
        for ax in axs[:, 0]:
            _shade_zoom(ax, win, label=False)
            _time_axis(ax, result, label=False)
        for ax in axs[:, 1]:
            ax.set_xlim(*win)
        axs[0, 0].set_ylabel(("$I$" if inertia else "parameters") + f" ({_param_unit()})")
        axs[1, 0].set_ylabel("$d$ (N m)")
        what = "Moment of inertia" if inertia else "Parameters"
        axs[0, 0].set_title(f"{what}, whole run (zoom window shaded)")
        axs[1, 0].set_title("Disturbance, whole run (zoom window shaded)")
        axs[0, 1].set_title(f"{what}, zoom {win[0]:.3g}–{win[1]:.3g} s")
        axs[1, 1].set_title(f"Disturbance, zoom {win[0]:.3g}–{win[1]:.3g} s")
        axs[1, 0].set_xlabel(_TIME)
        axs[1, 1].set_xlabel(_TIME)
        if len(names) > 1:
            _legend(axs[0, 0], loc="lower right", ncol=len(names))
        if len(D.joints) > 1:
            _legend(axs[1, 0], loc="lower right", ncol=len(D.joints))
        fig.suptitle(title, fontweight="bold")
    return _save(fig, path)


_ORDINAL = {1: "1st", 2: "2nd", 3: "3rd"}


def _theta_label(name: str) -> tuple[str, str]:
    """(legend label, unit) of estimate ``name`` ("k1[I]", "friction[fc1]", "l2[d1]")."""
    head, _, inner = name.partition("[")
    inner = inner.rstrip("]")
    if head == "friction":
        kind, idx = inner[:2], inner[2:]
        return (f"$f_{{v{idx}}}$ (N m s)", "N m s") if kind == "fv" else (f"$f_{{c{idx}}}$ (N m)", "N m")
    order = int(head[1:]) if head[1:].isdigit() else 0
    if head.startswith("k"):
        return name, _param_unit(order)
    if head.startswith("l"):
        return name, _dist_unit(order)
    return name, ""


def _group_title(group: str, entries) -> str:
    names = ", ".join(entries)
    if group == "friction":
        return f"{names}: friction"
    if group[:1] in "kl" and group[1:].isdigit():
        i = int(group[1:])
        what = "parameter" if group[0] == "k" else "disturbance"
        return f"{names}: {what} " + ("value" if i == 0 else f"{_ORDINAL.get(i, f'{i}th')}-order Taylor coefficient")
    return f"{names}: {group}"


def figure_estimates(result, path=None, title=None, zoom=None, zoom_width=1.0) -> Figure:
    """Estimated parameters, estimated disturbance, estimated moment of inertia (cf. paper Fig. 9).

    Left column: the components of theta, one panel per projection group (k0, k1, friction,
    l0, ...). Right column: d_hat against d_true over the run and on a ``zoom_width`` s window
    from ``zoom`` (default the settle time), and phi_hat (I_hat) against phi_true.
    Axes: number of groups + 3.
    """
    D = result.design
    c = controller_colour(result.controller)
    groups = list(D.group_names)
    G = max(len(groups), 1)
    win = _window(result, zoom_width, zoom)
    m = _mask(result.t, win)
    if title is None:
        title = f"Estimated parameters, disturbance and moment of inertia — {result.controller} (cf. paper Fig. 9)"
    palette = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#17becf"]
    with _Style():
        fig = _figure((11.5, max(6.5, 1.6 * G + 1.3)))
        sub_l, sub_r = fig.subfigures(1, 2, width_ratios=[1.0, 1.1], wspace=0.0)  # type: ignore[misc]  # two subfigures
        left = list(np.atleast_1d(sub_l.subplots(G, 1, sharex=True)))
        # no sharex across subfigures: matplotlib redraws the whole figure on every set_xlim then
        ax_d, ax_z, ax_i = sub_r.subplots(3, 1)
        for g, ax in enumerate(left):
            _time_axis(ax, result, label=False)
            if not groups:
                ax.text(0.5, 0.5, "no estimates", transform=ax.transAxes, ha="center")
                continue
            idx = np.flatnonzero(D.group == g)
            units = []
            for i, k in enumerate(idx.tolist()):
                lab, unit = _theta_label(D.theta_names[k])
                units.append(unit)
                ax.plot(result.t, result.theta[:, k], color=c if len(idx) == 1 else palette[i % len(palette)],
                        lw=0.7, label=lab + (" (fixed)" if D.gamma[k] <= 0 else ""))
            fixed = all(D.gamma[k] <= 0 for k in idx)
            ax.set_title(_group_title(groups[g], [D.theta_names[k] for k in idx]) + (" (fixed)" if fixed else ""),
                         loc="left")
            ax.set_ylabel(units[0] if len(set(units)) == 1 else " / ".join(dict.fromkeys(units)))
            if len(idx) > 1:
                _legend(ax, headroom=0.35, ncol=len(idx), fontsize=7)
        for ax in left[:-1]:
            ax.xaxis.set_tick_params(labelbottom=False)
        left[-1].set_xlabel(_TIME)
        adapt_d = _estimates_something(result, "l")
        for a, j in enumerate(D.joints):
            sfx = f", {_link(j)}" if len(D.joints) > 1 else ""
            for ax, mm, lw in ((ax_d, slice(None), 0.7), (ax_z, m, 1.1)):
                ax.plot(result.t[mm], result.d_hat[mm, a], color=c, lw=1.5 * lw, alpha=0.75,
                        label=rf"estimated $\hat{{d}}${sfx}" + ("" if adapt_d else " (not estimated)"))
                if result.d_true is not None:
                    ax.plot(result.t[mm], result.d_true[mm, a], color=TRUE_COLOUR, lw=lw, label=f"true $d${sfx}")
        _shade_zoom(ax_d, win, label=False)
        ax_d.set_ylabel("$d$ (N m)")
        ax_z.set_ylabel("$d$ (N m)")
        ax_d.set_title(r"Estimated disturbance $\hat{d}$ vs true $d$ (zoom window shaded)")
        ax_z.set_title(f"Disturbance, zoom {win[0]:.3g}–{win[1]:.3g} s")
        ax_z.set_xlim(*win)
        ax_z.set_xlabel(_TIME)
        for k, pn in enumerate(D.model.parameter_names):
            ax_i.plot(result.t, result.phi_hat[:, k], color=c, lw=1.3, alpha=0.75, label=f"estimated {_sym(pn, True)}")
            if result.phi_true is not None:
                ax_i.plot(result.t, result.phi_true[:, k], color=TRUE_COLOUR, lw=0.8, label=f"true {_sym(pn)}")
        inertia = _is_inertia(result)
        ax_i.set_ylabel(("$I$" if inertia else "parameters") + f" ({_param_unit()})")
        ax_i.set_title(r"Estimated moment of inertia $\hat{I}$ vs true $I$" if inertia else "Estimated parameters")
        ax_d.xaxis.set_tick_params(labelbottom=False)
        for ax in (ax_d, ax_i):
            _time_axis(ax, result, label=False)
        _legend(ax_d, headroom=0.25, ncol=2)
        _legend(ax_z, headroom=0.25, ncol=2)
        _legend(ax_i, headroom=0.25, ncol=2)
        ax_i.set_xlabel(_TIME)
        fig.suptitle(title, fontweight="bold")
    return _save(fig, path)


# ---------------------------------------------------------------------------------------
# comparisons
# ---------------------------------------------------------------------------------------

def figure_comparison(results: dict, path=None, title=None, zoom=None, zoom_width=0.2) -> Figure:
    """Controllers side by side on one scenario: one column per entry of ``results`` (label -> Result).

    Rows: tracking error (whole run), applied torque (whole run, the zoom window shaded) and the
    torque on a shared ``zoom_width`` s window starting at ``zoom`` (default the settle time of
    the first result). Each row has the same y-limits in every column. Each column is annotated
    with its peak |e| for t >= settle_time and its torque variation per second,
    sum |diff(tau)| / duration, of the controlled links. Axes: 3 x len(results).
    """
    if not results:
        raise ValueError("figure_comparison: needs at least one result")
    items = list(results.items())
    first = items[0][1]
    win = _window(first, zoom_width, zoom)
    f, u = _error_scale(*[r.e for _, r in items])
    n = len(items)
    if title is None:
        scen = sorted({r.scenario.name for _, r in items})
        title = f"{' / '.join(scen)}: " + " vs ".join(k for k, _ in items)
    with _Style():
        fig = _figure((max(3.3 * n + 0.8, 6.5), 7.8))
        axs = fig.subplots(3, n, sharey="row", squeeze=False)
        for col, (label, r) in enumerate(items):
            c = controller_colour(r.controller)
            D = r.design
            met = _short_metrics(r)
            ax_e, ax_u, ax_z = axs[:, col]
            _shade_settle(ax_e, r)
            m = _mask(r.t, win)
            for a, j in enumerate(D.joints):
                ax_e.plot(r.t, f * r.e[:, a], color=c, lw=0.6)
                ax_u.plot(r.t, r.tau[:, j], color=c, lw=0.5)
                ax_z.plot(r.t[m], r.tau[m, j], color=c, lw=0.9, marker=".", ms=2.0)
            _shade_zoom(ax_u, win, label=False)
            for ax in (ax_e, ax_u):
                _time_axis(ax, r, label=False)
            ax_z.set_xlim(*win)
            ax_z.set_xlabel(_TIME)
            settle = float(r.scenario.loop.settle_time)
            ax_e.set_title(f"{label}\npeak $|e|$, $t \\geq {settle:g}$ s: "
                           f"{_fmt_list(met['peak_error_settled'], lambda x: f'{x * f:.3g}')} {u}",
                           color=c, fontweight="bold")
            ax_u.set_title(f"torque variation {_fmt_list(met['torque_variation_per_s'], _fmt_tv)}", color=c)
            ax_z.set_title(f"zoom {win[0]:.3g}–{win[1]:.3g} s", color="0.25")
        axs[0, 0].set_ylabel(f"tracking error $e$ ({u})")
        axs[1, 0].set_ylabel(r"torque $\tau$ (N m)")
        axs[2, 0].set_ylabel(r"torque $\tau$, zoom (N m)")
        for row in range(3):
            for ax in axs[row, 1:]:
                ax.yaxis.set_tick_params(labelleft=False)
        from matplotlib.patches import Patch

        fig.legend(handles=[Patch(color=SETTLE_COLOUR, alpha=0.5, label="before settle time (not in peak |e|)"),
                            Patch(facecolor=ZOOM_COLOUR, alpha=0.35, edgecolor=ZOOM_EDGE,
                                  label="zoom window (bottom row)")],
                   loc="outside lower center", ncol=2, frameon=False)
        fig.suptitle(title, fontweight="bold")
    return _save(fig, path)


def _log_label(x, _pos=None) -> str:
    if x <= 0:
        return ""
    if 1e-3 <= x < 1e4:
        return f"{x:g}"
    return f"$10^{{{round(np.log10(x))}}}$"


def figure_controller_bars(metrics: dict, path=None, title=None) -> Figure:
    """Bar charts (log scale) of peak_error_settled and torque_variation_per_s, joint 0, per controller.

    ``metrics`` maps a label to a dict as returned by ``Result.metrics()`` (values per joint;
    the first entry is used). The bar colour is the controller's (``metrics[...]["controller"]``).
    """
    from matplotlib.ticker import FuncFormatter, NullFormatter

    if not metrics:
        raise ValueError("figure_controller_bars: needs at least one metrics dict")
    labels = list(metrics)

    def first(m, key):
        v = m.get(key)
        if v is None:
            return np.nan
        v = np.atleast_1d(np.asarray(v, float))
        return float(v[0]) if v.size else np.nan

    pe = np.array([first(metrics[k], "peak_error_settled") for k in labels])
    tv = np.array([first(metrics[k], "torque_variation_per_s") for k in labels])
    colours = [controller_colour(metrics[k].get("controller", k)) for k in labels]
    if title is None:
        scen = sorted({str(m.get("scenario", "")) for m in metrics.values()} - {""})
        title = "Controller comparison" + (f": {', '.join(scen)}" if scen else "")
    f, u = _error_scale(pe[np.isfinite(pe)])
    settle = {m.get("settle_time") for m in metrics.values()} - {None}
    s_txt = f", $t \\geq {settle.pop():g}$ s" if len(settle) == 1 else ", after settle time"
    rot = len(labels) > 3
    with _Style():
        fig = _figure((max(7.5, 1.5 * len(labels) + 3.5), 4.4))
        axs = fig.subplots(1, 2)
        x = np.arange(len(labels))
        for ax, vals, scale, ylabel, ttl, fmt in (
            (axs[0], pe, f, f"peak $|e|$ ({u})", f"Peak tracking error, link 1{s_txt}", "{:.3g}"),
            (axs[1], tv, 1.0, r"$\Sigma|\Delta\tau|$ / duration (N m/s)", "Torque variation per second, link 1",
             "{:,.0f}"),
        ):
            v = vals * scale
            ok = np.isfinite(v) & (v > 0)
            ax.bar(x[ok], v[ok], color=[colours[i] for i in np.flatnonzero(ok)], width=0.65,
                   edgecolor="black", linewidth=0.5, zorder=2)
            ax.set_yscale("log")
            if ok.any():
                lo, hi = v[ok].min(), v[ok].max()
                ax.set_ylim(10 ** np.floor(np.log10(lo) - 0.3), 10 ** (np.log10(hi) + 0.45))
            ax.yaxis.set_major_locator(LogLocator(base=10.0))
            ax.yaxis.set_major_formatter(FuncFormatter(_log_label))
            ax.yaxis.set_minor_formatter(NullFormatter())
            for i in range(len(labels)):
                if ok[i]:
                    txt = fmt.format(v[i]) if v[i] >= 100 or fmt == "{:.3g}" else f"{v[i]:.3g}"
                    y = v[i]
                else:
                    txt, y = "n/a", ax.get_ylim()[0]
                ax.annotate(txt, (x[i], y), xytext=(0, 3), textcoords="offset points", ha="center",
                            va="bottom", fontsize=8)
            ax.set_xticks(x, labels, rotation=20 if rot else 0, ha="right" if rot else "center")
            ax.set_xlim(-0.6, len(labels) - 0.4)
            ax.set_ylabel(ylabel)
            ax.set_title(ttl)
            ax.grid(axis="x", visible=False)
            ax.grid(axis="y", which="major", alpha=0.4)
        fig.suptitle(title, fontweight="bold")
    return _save(fig, path)
