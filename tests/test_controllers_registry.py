"""The registry of named controllers (tvadapt.controllers._registry): each name is one Family of one module, and the
Design that build_design makes for it has exactly the choices its Family states."""

from __future__ import annotations

import numpy as np
import pytest

import tvadapt
from tvadapt._errors import ScenarioError
from tvadapt.controllers import _registry as registry
from tvadapt.controllers._build import build_design


def test_every_name_is_one_family_of_one_module():
    owners = {}
    for m in registry.MODULES:
        for f in m.FAMILIES:
            assert f.name not in owners, f"{f.name} in {owners.get(f.name)} and {m.__name__}"
            owners[f.name] = m.__name__
    assert set(owners) == set(registry.CONTROLLER_NAMES) == set(tvadapt.CONTROLLER_NAMES)
    assert registry.CONTROLLER_NAMES[0] == "taylor-adaptive" and len(set(registry.CONTROLLER_NAMES)) == len(owners)
    with pytest.raises(ScenarioError, match=r"^controller: unknown name 'nope'; allowed: taylor-adaptive, "):
        registry.family("nope")


@pytest.mark.parametrize("name", registry.CONTROLLER_NAMES)
def test_the_design_has_its_familys_choices(name):
    sc = tvadapt.scenario("paper-single-link")
    fam = registry.family(name)
    D = build_design(sc, name)
    g = sc.control.gains
    polynomial = np.arange(D.coef_param.shape[0])
    assert bool(np.any(D.gamma[polynomial] > 0)) == fam.adaptive
    if not fam.adaptive:  # fixed at the nominal values
        assert D.theta0[polynomial].tolist() == [g.nominal[D.model.parameter_names[j]] for j in D.coef_param]
    assert (D.interval_samples > 0) == fam.intervals
    assert D.order_d == (g.disturbance_order if fam.taylor_orders else fam.disturbance_order)
    assert D.order_phi.tolist() == ([g.order.get(k, 1) for k in D.model.parameter_names] if fam.taylor_orders
                                   else [1] * len(D.model.parameter_names))
    assert bool(np.any(D.dd > 0) or np.any(D.dphi > 0)) == (fam.robust != "none" and g.robust != "off")
    assert D.feedforward_desired == fam.feedforward_desired and D.reexpand == fam.reexpand
    rate = [e for e in range(D.n_theta) if e >= D.coef_param.shape[0] + D.fric_col.shape[0]
            and D.dist_order[e - D.coef_param.shape[0] - D.fric_col.shape[0]] == 1]
    if rate:  # the disturbance's l1 entries: a rate state has no projection set (an unbounded half-width)
        assert all(D.half_width[e] >= 1e12 for e in rate) == fam.rate_state
