"""The one matplotlib guard (tvadapt.output._mpl): without matplotlib every writer of figures skips them with one line
naming itself and how to install the extra, and a caller that must draw gets one ImportError saying the same."""

from __future__ import annotations

import io
import sys

import pytest

from tvadapt.experiments import _separation as separation
from tvadapt.experiments.study import _maps as maps
from tvadapt.experiments.tuning import _report as tuning_report
from tvadapt.output import _mpl as mpl
from tvadapt.output import _sweep as sweep_output


@pytest.fixture
def no_matplotlib(monkeypatch):
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # "import matplotlib" raises ImportError


def test_every_writer_of_figures_skips_them_with_one_line(no_matplotlib, tmp_path):
    calls = {
        "sweep: figures skipped": lambda log: sweep_output.figures(None, None, tmp_path, log),
        "study: maps skipped": lambda log: maps.draw_maps(None, None, None, tmp_path, log),
        "tune: figures not drawn": lambda log: tuning_report.single_figures(None, None, "x", tmp_path, log),
        "separation: figures not drawn": lambda log: separation._figure(None, None, tmp_path, log),
    }
    for what, call in calls.items():
        log = io.StringIO()
        assert call(log) == []
        assert log.getvalue() == f"tvadapt {what}: matplotlib is not installed (pip install 'tvadapt[plot]')\n"
    log = io.StringIO()
    assert tuning_report.compare_figures(None, "x", tmp_path, log) == [] and log.getvalue().count("\n") == 1
    assert not any(tmp_path.iterdir())
    with pytest.raises(ImportError, match=r"^figures needs matplotlib: pip install 'tvadapt\[plot\]'$"):
        mpl.require("figures")


def test_with_matplotlib_nothing_is_skipped():
    pytest.importorskip("matplotlib")
    log = io.StringIO()
    assert mpl.available() and not mpl.missing(log, "x") and log.getvalue() == ""
    mpl.require("figures")
    assert mpl.pyplot().get_backend().lower() == "agg"
