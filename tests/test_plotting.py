"""Plotting: every figure function writes a non-empty PNG and returns a Figure with the expected axes."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import pytest
from matplotlib.figure import Figure

import tvadapt
from conftest import shortened
from tvadapt.output import _figures as plotting

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def short(name: str):
    """The scenario cut to 0.5 s with settle_time 0.1 s (dataclasses.replace on its loop)."""
    return shortened(name, duration=0.5, settle=0.1)


@pytest.fixture(scope="module")
def single():
    sc = short("paper-single-link")
    return {c: tvadapt.simulate(sc, c, progress=False) for c in ("taylor-adaptive", "robust")}


@pytest.fixture(scope="module")
def two_link():
    return tvadapt.simulate(short("paper-two-link"), "taylor-adaptive", progress=False)


def check(fig, path, n_axes):
    from matplotlib._pylab_helpers import Gcf

    try:
        assert isinstance(fig, Figure)
        assert len(fig.axes) == n_axes
        data = path.read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 10_000
        # not registered with pyplot: nothing keeps the figure alive in its global state
        assert all(m.canvas.figure is not fig for m in Gcf.get_all_fig_managers())
    finally:
        fig.clear()


def test_plot_result(single, two_link, tmp_path):
    ad, rb = single["taylor-adaptive"], single["robust"]
    # e, tau, phi, d, + normalised estimates (adaptive only), + V
    check(plotting.plot_result(ad, tmp_path / "a.png"), tmp_path / "a.png", 6)
    check(plotting.plot_result(rb, tmp_path / "r.png"), tmp_path / "r.png", 5)
    check(plotting.plot_result(two_link, tmp_path / "t.png"), tmp_path / "t.png", 6)
    check(ad.plot(tmp_path / "m.png"), tmp_path / "m.png", 6)


def test_plot_result_without_path_returns_figure(single):
    fig = plotting.plot_result(single["robust"])
    assert isinstance(fig, Figure)
    fig.clear()


def test_figure_states(single, tmp_path):
    for c, r in single.items():
        p = tmp_path / f"states-{c}.png"
        check(plotting.figure_states(r, p, f"{c} (cf. paper Fig. 4)"), p, 3)


def test_figure_parameters(single, tmp_path):
    for c, r in single.items():
        p = tmp_path / f"params-{c}.png"
        check(plotting.figure_parameters(r, p), p, 2)


def test_figure_torque(single, two_link, tmp_path):
    for c, r in single.items():
        p = tmp_path / f"torque-{c}.png"
        check(plotting.figure_torque(r, p, f"{c} (cf. paper Fig. 3)"), p, 2)
    p = tmp_path / "torque-two.png"
    check(plotting.figure_torque(two_link, p, zoom=0.2, zoom_width=0.1), p, 2)


def test_figure_two_link(two_link, tmp_path):
    p = tmp_path / "fig7.png"
    check(plotting.figure_two_link(two_link, p), p, 5)  # e + (velocity, torque) per link


def test_figure_computed_I_d(two_link, tmp_path):
    p = tmp_path / "fig8.png"
    check(plotting.figure_computed_I_d(two_link, p), p, 4)  # the window is clipped to the short run


def test_figure_estimates(single, two_link, tmp_path):
    for r in (single["taylor-adaptive"], single["robust"], two_link):
        p = tmp_path / f"est-{r.scenario.name}-{r.controller}.png"
        check(plotting.figure_estimates(r, p), p, len(r.design.group_names) + 3)


def test_figure_comparison(single, tmp_path):
    p = tmp_path / "cmp.png"
    check(plotting.figure_comparison(single, p, "robust vs adaptive"), p, 3 * len(single))


def test_figure_controller_bars(single, tmp_path):
    metrics = {c: r.metrics() for c, r in single.items()}
    p = tmp_path / "bars.png"
    check(plotting.figure_controller_bars(metrics, p, "short run"), p, 2)


def test_controller_colours_are_distinct():
    cols = [plotting.controller_colour(c) for c in tvadapt.CONTROLLER_NAMES]
    assert len(set(cols)) == len(cols)
    assert plotting.controller_colour("something-else").startswith("#")


def test_empty_inputs_are_errors():
    with pytest.raises(ValueError):
        plotting.figure_comparison({})
    with pytest.raises(ValueError):
        plotting.figure_controller_bars({})


def test_plot_result_of_a_diverged_run(tmp_path):
    """A run that diverges grows toward the float limits before its state turns non-finite (PD with Kv = 1e6 at
    Ts = 2 ms: unstable as sampled). Its summary figure is still drawn, every line without its samples beyond
    DRAWN_LIMIT (matplotlib cannot place ticks near 1e308), and says DIVERGED in its title."""
    import numpy as np

    from tvadapt.scenarios._io import with_settings
    sc = with_settings(tvadapt.scenario("paper-single-link"), {("controllers", "pd-ff", "Kv"): [1e6]})
    import warnings
    # the overflow on the way and the metrics' NaN after it warn (numpy's RuntimeWarning, as the CLI shows them)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = tvadapt.simulate(sc, "pd-ff", progress=False)
        assert r.status == "diverged"
        path = tmp_path / "summary.png"
        fig = plotting.plot_result(r, path=path)
    assert path.read_bytes().startswith(PNG_MAGIC)
    assert "DIVERGED" in fig._suptitle.get_text()
    for ax in fig.axes:
        for line in ax.get_lines():
            y = np.asarray(line.get_ydata(), dtype=float)
            assert not (np.abs(y[np.isfinite(y)]) > plotting.DRAWN_LIMIT).any()
            lo, hi = ax.get_ylim()
            assert np.isfinite(lo) and np.isfinite(hi) and max(abs(lo), abs(hi)) < 10 * plotting.DRAWN_LIMIT
