"""The one list of boundary rules (tvadapt.engine._pack.Reset): the scenario's names, the kernel's codes, and an
unknown name an error wherever it enters (the scenario, or a Design changed by hand), never a silent default."""

from __future__ import annotations

import dataclasses

import pytest

import tvadapt
from tvadapt._errors import ScenarioError
from tvadapt.controllers._build import build_design
from tvadapt.engine import _kernel as kernel
from tvadapt.engine._pack import Reset, design_arrays
from tvadapt.scenarios._io import with_settings


def test_the_names_and_the_kernels_codes_are_one_list():
    assert [r.value for r in Reset] == ["recentre", "hold", "restart", "smooth"]
    assert (kernel.RECENTRE, kernel.HOLD, kernel.RESTART, kernel.SMOOTH) == tuple(r.code for r in Reset)
    assert len({r.code for r in Reset}) == len(Reset)


@pytest.mark.parametrize("rule", [r.value for r in Reset])
def test_each_rule_reaches_the_kernel_as_its_code(rule):
    sc = with_settings(tvadapt.scenario("paper-single-link"), {"control.gains.reset": rule})
    D = build_design(sc)
    assert D.reset is Reset(rule) and design_arrays(D).reset == Reset(rule).code


def test_an_unknown_name_is_an_error_not_recentre():
    D = build_design(tvadapt.scenario("paper-single-link"))
    with pytest.raises(ScenarioError, match=r"^Design.reset: must be one of recentre, hold, restart, smooth, got 'Hold'$"):
        design_arrays(dataclasses.replace(D, reset="Hold"))
    with pytest.raises(ScenarioError, match=r"^scenario: control.gains.reset: must be one of recentre, hold, restart, smooth, got 'x'$"):
        tvadapt.scenario(with_settings(tvadapt.scenario("paper-single-link"), {"control.gains.reset": "x"}))
