"""The scenario files in examples/ run as documented.

``paper-two-link-delay-tuned.toml`` is issue 6's delay target: the paper's two-link twin with one
sample of computation delay and a tuned taylor-adaptive law. The thresholds are the issue's
requirement (link-1 peak error after the 10 s settling time at most 2.5e-4 rad, the command within
the 240 N m limit before saturation at every sample, the estimates in their sets), not the value
the file happens to give (1.9e-4 rad when it was written).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import tvadapt
from tvadapt.experiments._reproduce import have_robot_data

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


# the tuned file's c_r = 6e4 is a tuned gain, not a bound of d''' (3.7e8 with delay): the run says so
@pytest.mark.filterwarnings("ignore::tvadapt._errors.BoundExceededWarning")
def test_tuned_delay_example_meets_the_issue_target():
    sc = tvadapt.scenario(str(EXAMPLES / "paper-two-link-delay-tuned.toml"))
    assert sc.loop.delay == 1 and sc.loop.velocity == "difference" and sc.loop.counts_per_rev == 156400
    assert sc.loop.settle_time == 10.0 and sc.loop.torque_limit[0] == 240.0
    m = tvadapt.simulate(sc, "taylor-adaptive").metrics()
    assert m["status"] == "ok" and m["estimates_within_sets"]
    assert m["peak_error_settled"][0] <= 2.5e-4
    assert m["peak_torque_command"][0] <= 240.0 and m["saturated_fraction"][0] == 0.0
    assert m["peak_robust_term"][0] > 0.0  # the paper's robust term is on, not tuned away


# --- examples/designed: made by `tvadapt design` (the command in each file's first lines) -------------------------
# Each file is checked by runs of the file itself against the design's constraints (docs/design.md, "Constraints")
# and against the hand-made gains the built-in scenario carried before its designs
# (tvadapt.experiments.study.hand_made), run here on the same plant and loop: the designed taylor-adaptive law must
# do better than the hand-made one, and its margin runs must still run.
# The issue's target where the design meets it (ideal sensing <= 3e-5 rad; the resolver twin <= 1.2e-4 with r = 2); the
# delayed one is not met (docs/design.md).
DESIGNED = [("paper-single-link.toml", "paper-single-link", {}, None),
            ("paper-two-link-ideal.toml", "paper-two-link-ideal", {}, 3e-5),
            ("paper-two-link.toml", "paper-two-link", {}, None),
            ("paper-two-link-r2.toml", "paper-two-link", {}, 1.2e-4),  # the resolver twin with r = 2 (--disturbance-order)
            ("paper-two-link-delay1.toml", "paper-two-link",
             {"loop.delay": 1, "control.gains.disturbance_derivative_bound": [5.0e8]}, None),
            ("filling-arm.toml", "filling-arm", {}, None),
            ("sep-single-link-fast.toml", "sep-single-link-fast", {}, None),
            ("sep-single-link-payload.toml", "sep-single-link-payload", {}, None),
            ("sep-two-link-delay.toml", "sep-two-link-delay", {}, None),
            ("sep-filling-fast.toml", "sep-filling-fast", {}, None),
            ("sep-two-link-fast.toml", "sep-two-link-fast", {}, None),
            ("panda-pick-place.toml", "panda-pick-place", {}, None)]  # its "hand-made" file: the rule's gains
NEEDS = {"panda-pick-place": pytest.mark.skipif(not have_robot_data(), reason="the Panda's URDF: the 'urdf' extra")}
# Designs whose margin runs hold with glibc's FMA variants of sin, cos, exp and pow (the libm they were designed on) and
# fail without them: paper-two-link-delay1's centres -30% run commands 186 N m with them and 989 N m without (limit 240),
# its delay + 1 run 236 and 256 N m (docs/design.md, "Its margin runs hold on one libm"). Their nominal run is checked
# everywhere; their margin runs where the libm is the one they were designed with.
CPU_DEPENDENT_MARGINS = {"paper-two-link-delay1.toml"}


def _fma_libm() -> bool:
    """True where glibc's libm runs its FMA variants: the CPU has FMA and GLIBC_TUNABLES does not switch them off."""
    try:
        flags = Path("/proc/cpuinfo").read_text().split()
    except OSError:
        return False
    return "fma" in flags and "-FMA" not in os.environ.get("GLIBC_TUNABLES", "")


@pytest.mark.filterwarnings("ignore::tvadapt._errors.BoundExceededWarning")  # the hand-made gains under delay exceed their c_r
@pytest.mark.parametrize("name,builtin,settings,target",
                         [pytest.param(*d, id=d[0], marks=NEEDS.get(d[1], ())) for d in DESIGNED])
def test_designed_example_beats_the_hand_made_gains_and_passes_its_margin_runs(name, builtin, settings, target):
    from tvadapt.experiments._robustness import envelope
    from tvadapt.experiments.design._margin import MARGIN_FACTOR, MARGINS, margin_data
    from tvadapt.scenarios._io import with_settings
    from tvadapt.scenarios._scenario import Scenario
    from tvadapt.scenarios._schema import from_dict, to_dict
    path = EXAMPLES / "designed" / name
    text = path.read_text()
    assert text.startswith("# Designed by `tvadapt design`") and f"--out examples/designed/{name}" in text
    sc = tvadapt.scenario(str(path))
    from tvadapt.experiments.study import hand_made
    hand = with_settings(hand_made(builtin), settings) if settings else hand_made(builtin)
    assert sc.loop.delay == hand.loop.delay and sc.loop.velocity == hand.loop.velocity
    assert sc.loop.counts_per_rev == hand.loop.counts_per_rev and sc.loop.torque_limit == hand.loop.torque_limit
    c = "taylor-adaptive"
    joints = [int(j) for j in sc.control.joints] or list(range(len(sc.plant_spec.q0)))  # none listed: every joint
    assert joints  # the worst controlled joint is scored, as the design scores it

    def within(m):  # no torque limit stated (the single link): nothing to exceed
        return all(m["peak_torque_command"][j] <= sc.loop.torque_limit[j] for j in joints) if sc.loop.torque_limit else True

    import re

    from tvadapt.experiments.design._margin import tool_error
    tool = re.search(r"^#   tvadapt design .* --tool (\S+)", text, re.M)  # designed with --tool: scored by that link's error

    def error(r, m):  # what the design scored: the tool's peak position error (m), else the worst joint's (rad)
        return tool_error(r, tool.group(1))[0] if tool else max(m["peak_error_settled"])

    r = tvadapt.simulate(sc, c)
    m = r.metrics()
    assert m["status"] == "ok" and m["estimates_within_sets"] and within(m)
    rh = tvadapt.simulate(hand, c)
    before = error(rh, rh.metrics())
    err = error(r, m)
    assert err < before
    if target is not None:
        assert err <= target
    if name in CPU_DEPENDENT_MARGINS and not _fma_libm():
        pytest.skip(f"{name}: its margin runs hold only with glibc's FMA libm, not this one (docs/design.md)")
    data = to_dict(sc)
    env = envelope(sc)
    for which in MARGINS:
        rm = tvadapt.simulate(from_dict(Scenario, margin_data(data, c, which, env)), c)
        mm = rm.metrics()
        assert mm["status"] == "ok" and within(mm), which
        assert error(rm, mm) <= MARGIN_FACTOR * err, which



# The built-in scenarios carry these designs (docs/design.md): each builds every controller with its design file's
# gains, and the rest of the scenario is the file's, so the figures and margin runs checked above are the built-in
# scenario's. The resolver twin ships the r = 2 design (the better). The design's [controllers.taylor-adaptive]
# repeats [control.gains]; the built-in files leave it out (so that --set control.gains.KEY reaches the Taylor law),
# and the twins state in [control.gains] the ranges the design reads (so that `tvadapt design NAME` runs on them).
CARRIED = {"paper-single-link": "paper-single-link.toml", "paper-two-link-ideal": "paper-two-link-ideal.toml",
           "paper-two-link": "paper-two-link-r2.toml", "filling-arm": "filling-arm.toml",
           "sep-single-link-fast": "sep-single-link-fast.toml", "sep-single-link-payload": "sep-single-link-payload.toml",
           "sep-two-link-delay": "sep-two-link-delay.toml", "sep-filling-fast": "sep-filling-fast.toml",
           "sep-two-link-fast": "sep-two-link-fast.toml", "panda-pick-place": "panda-pick-place.toml"}
# A design the design file marks NOT ACCEPTED is not carried: the built-in keeps that controller's hand-made gains
# (docs/design.md: the Panda's slotine-li fails its delay + 1 run at budget 200).
KEPT = {"panda-pick-place": {"slotine-li"}}


def _same_controller(a, b, c):
    """The frozen controller data of ``c`` (gains, coefficients, sets, bounds) equal field by field; the desired
    motion, a signal object, is compared with the rest of the scenario."""
    import dataclasses

    import numpy as np

    from tvadapt.controllers._build import build_design
    da, db = build_design(a, c), build_design(b, c)
    for f in dataclasses.fields(da):
        if f.name != "desired":
            x, y = getattr(da, f.name), getattr(db, f.name)
            assert np.array_equal(np.asarray(x), np.asarray(y)) if isinstance(x, np.ndarray) else x == y, (c, f.name)


@pytest.mark.parametrize("builtin", [pytest.param(b, marks=NEEDS.get(b, ())) for b in sorted(CARRIED)])
def test_builtin_scenario_carries_its_design_for_every_controller(builtin):
    import tomllib

    from tvadapt.controllers._build import effective_gains
    from tvadapt.controllers._registry import CONTROLLER_NAMES
    from tvadapt.scenarios import builtin_text
    from tvadapt.scenarios._schema import to_dict
    path = EXAMPLES / "designed" / CARRIED[builtin]
    ours, designed = tvadapt.scenario(builtin), tvadapt.scenario(str(path))
    stated = ("parameter_error", "parameter_rate", "disturbance_bound")  # the twins state them for the design (robust's)
    kept = KEPT.get(builtin, set())
    for c in kept:  # not accepted, so not carried: the hand-made gains, the same controller as the hand-made file's
        from tvadapt.experiments.study import hand_made
        note = [ln for ln in path.read_text().splitlines() if ln.startswith(f"# {c}: designed by `tvadapt design`")]
        assert len(note) == 1 and "; NOT ACCEPTED: " in note[0], c  # the design file says so
        _same_controller(ours, hand_made(builtin), c)
    for c in (c for c in CONTROLLER_NAMES if c not in kept):
        a, b = to_dict(effective_gains(ours, c)), to_dict(effective_gains(designed, c))
        for k in stated if c != "robust" else ():
            a.pop(k, None), b.pop(k, None)
        assert a == b, c
    a, b = to_dict(ours), to_dict(designed)
    if ours.control.design_model:  # a twin: the ranges `tvadapt design` reads are stated, as the hand-made file has them
        from tvadapt.experiments.study import hand_made
        hand = to_dict(hand_made(builtin))["control"]["gains"]
        assert all(a["control"]["gains"][k] == hand[k] for k in stated)
    for d in (a, b):
        d.pop("controllers")
        for k in stated:
            d["control"]["gains"].pop(k, None)
    assert a == b
    text = builtin_text(builtin)
    assert f"--controller {','.join(CONTROLLER_NAMES)} " in text and "hand-made" in text  # every controller, the command
    assert set(tomllib.loads(text)["controllers"]) == set(CONTROLLER_NAMES) - {"taylor-adaptive"}

# --- examples/from-scratch: a scenario written without gains, and what `tvadapt design` made of it ---------------
@pytest.mark.filterwarnings("ignore::tvadapt._errors.BoundExceededWarning")
def test_from_scratch_scenario_has_no_gains_and_its_design_holds_every_controller():
    import tomllib

    from tvadapt._errors import ScenarioError
    from tvadapt.experiments._robustness import envelope
    from tvadapt.experiments.design._margin import MARGIN_FACTOR, MARGINS, margin_data
    from tvadapt.scenarios._scenario import Scenario
    from tvadapt.scenarios._schema import from_dict, to_dict
    bare = EXAMPLES / "from-scratch" / "turntable.toml"
    raw = tomllib.loads(bare.read_text())
    assert raw["control"]["gains"] == {"nominal": {"I": 1.5}} and "controllers" not in raw  # nothing else given
    with pytest.raises(ScenarioError):
        tvadapt.scenario(str(bare))  # not runnable as written: the design completes it
    path = EXAMPLES / "from-scratch" / "turntable-designed.toml"
    assert "--out examples/from-scratch/turntable-designed.toml" in path.read_text()
    sc = tvadapt.scenario(str(path))
    data, env, limit = to_dict(sc), envelope(sc), sc.loop.torque_limit[0]
    for c in ("taylor-adaptive", "robust", "slotine-li", "slotine-li-bias", "pd-ff", "slotine-li-bias-rate"):
        m = tvadapt.simulate(sc, c).metrics()
        assert m["status"] == "ok" and m["estimates_within_sets"] and m["peak_torque_command"][0] <= limit, c
        for which in MARGINS:
            mm = tvadapt.simulate(from_dict(Scenario, margin_data(data, c, which, env)), c).metrics()
            assert mm["status"] == "ok" and mm["peak_torque_command"][0] <= limit, (c, which)
            assert mm["peak_error_settled"][0] <= MARGIN_FACTOR * m["peak_error_settled"][0], (c, which)
