"""Every controller on every built-in scenario: the exported C as the law of tvadapt's closed loop, bit for bit.

The comparison, the flags and why bitwise holds: tests/test_export.py (a file of its own so that pytest-xdist runs
the two files' compiles, about 0.3 s of CPU each, on both workers).
"""

from __future__ import annotations

import dataclasses

import pytest

import tvadapt
from test_export import EXPORTABLE, SHORT, WHOLE_RUN_SCENARIOS, pytestmark, same_in_loop  # noqa: F401 - pytestmark: the same skips


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("export-matrix")

@pytest.mark.parametrize("controller", [c for c in tvadapt.CONTROLLER_NAMES if c != "taylor-adaptive"])
@pytest.mark.parametrize("name", EXPORTABLE)
def test_every_controller_on_every_builtin_scenario(monkeypatch, build_dir, name, controller):
    """Whole runs, but the filling arm's (12 s and 8 s, 3 joints) cut to 1 s and the Panda's (10 s, 7 joints, its
    recursive regressor) to 0.3 s: the C law is the same, the loop's plant dearer."""
    same_in_loop(monkeypatch, build_dir, shortened(name), controller)


def shortened(name):
    sc = tvadapt.scenario(name)
    if name in SHORT:
        sc = dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=SHORT[name], settle_time=min(0.1, SHORT[name])))
    return sc


# the scenarios' own controllers but those run whole with both flag sets by test_export.test_taylor_adaptive_whole_run_bitwise
@pytest.mark.parametrize("name", [n for n in EXPORTABLE if n not in WHOLE_RUN_SCENARIOS])
def test_the_scenarios_own_controller(monkeypatch, build_dir, name):
    same_in_loop(monkeypatch, build_dir, shortened(name))
