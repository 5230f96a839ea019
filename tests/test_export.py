"""The exported C (tvadapt export, docs/export.md) equals tvadapt's own step, bit for bit.

Each case exports a controller, compiles it with the system compiler (``-std=c99 -O2 -Wall -Wextra -Werror
-pedantic``; the paper's scenarios also with ``-ffp-contract=off``), loads it with ctypes and runs it as the law of
tvadapt's compiled closed loop for the whole run (tests/export_harness.py): every logged torque (commanded and
applied), estimate, s, robust term and state is compared with tvadapt's own run of the same scenario with ``==``.
Bitwise is the claim because both sides do the same IEEE double operations in the same order (law.c is a
statement-by-statement transcription, the model's regressors are translated from the Python source numba
compiles, neither side contracts a*b+c into an FMA: x86-64 without -march has no FMA instruction and numba compiles
without fastmath) and call the same libm for pow, exp, log, sin and cos. The one test of the harness itself
(test_the_harness_sees_a_one_ulp_change) shows a change of one ulp in one design constant fails the comparison.
The variants model-prediction-max and largest run the law at the largest lookahead it allows (MAX_SENT commands in
flight) and with every buffer at its largest: law.c's sent buffer sized one command short (TVA_MAX_SENT 7) passes
the lookahead-2 cases and fails these two (applied, seen to fail, reverted).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import tvadapt
from export_harness import CC, FLAGS, NO_CONTRACT, Law, assert_same_run, c_run, compile_export
from test_controller import two_link_same_model
from tvadapt.controllers._build import build_design
from tvadapt.engine._build import numba_available
from tvadapt.engine._pack import MAX_SENT
from tvadapt.export import c_prefix, export_design
from tvadapt.scenarios import builtin_names
from tvadapt.scenarios._io import with_settings

pytestmark = [pytest.mark.skipif(CC is None, reason="no C compiler (gcc or cc) on PATH: the exported C is not compiled here"),
              pytest.mark.skipif(not numba_available(), reason="the closed loop around the C law is tvadapt's compiled loop (numba)")]

EXPORTABLE = builtin_names()
SHORT = {"filling-arm": 1.0, "sep-filling-fast": 1.0, "panda-pick-place": 0.3}  # s: the dearer plants' runs cut short
WHOLE_RUN_SCENARIOS = ("paper-single-link", "paper-two-link", "filling-arm")  # taylor-adaptive, whole, both flag sets


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("export")


def exported(sc, controller=None):
    design = build_design(sc, controller, sc.plant)
    return export_design(design, c_prefix(f"{sc.name}_{controller or sc.controller}"))


def law(build_dir, sc, controller=None, flags=FLAGS) -> Law:
    ex = exported(sc, controller)
    return Law(compile_export(ex, build_dir, flags), ex)


_REFERENCE: dict = {}  # tvadapt's own runs of the whole-run cases, made once for both flag sets


def same_in_loop(monkeypatch, build_dir, sc, controller=None, flags=FLAGS, reuse: str = ""):
    """``reuse``: a name under which tvadapt's own run of ``sc`` is kept for the next call (the same scenario)."""
    ref = _REFERENCE.get(reuse) if reuse else None
    if ref is None:
        ref = tvadapt.simulate(sc, controller, engine="compiled")
        if reuse:
            _REFERENCE[reuse] = ref
    got = c_run(monkeypatch, law(build_dir, sc, controller, flags), sc, controller)
    assert_same_run(ref, got, f"{sc.name} / {controller or sc.controller} ({' '.join(flags)})")
    return ref


@pytest.mark.parametrize("flags", [FLAGS, NO_CONTRACT], ids=["O2", "fp-contract-off"])
@pytest.mark.parametrize("name", WHOLE_RUN_SCENARIOS)
def test_taylor_adaptive_whole_run_bitwise(monkeypatch, build_dir, name, flags):
    """The scenario's own controller (taylor-adaptive) for the whole run; the filling arm is a model derived from its
    Lagrangian (SymPy), its regressors translated from the generated module."""
    ref = same_in_loop(monkeypatch, build_dir, tvadapt.scenario(name), None, flags, reuse=name)
    assert ref.complete and ref.status == "ok"


# the law's options on the two-link arm with its own two-link design model (both joints controlled): each a setting
VARIANTS = {
    "order-3": {"control.gains.order": {"p1": 3, "p2": 2, "p3": 1}, "control.gains.gamma.p1": [1.0, 10.0, 100.0],
                "control.gains.sets.p1": {"centre": [3.4, 0.0, 0.0], "half_width": [1.0, 5.0, 20.0]}},
    "disturbance-order-3": {"control.gains.disturbance_order": 3, "control.gains.gamma.d1": [100.0, 1000.0, 1e4],
                            "control.gains.gamma.d2": [100.0, 1000.0, 1e4],
                            "control.gains.sets.d1": {"centre": [0.0, 0.0, 0.0], "half_width": [60.0, 500.0, 5000.0]},
                            "control.gains.sets.d2": {"centre": [0.0, 0.0, 0.0], "half_width": [60.0, 500.0, 5000.0]}},
    "hold": {"control.gains.reset": "hold"},
    "restart": {"control.gains.reset": "restart"},
    "smooth": {"control.gains.reset": "smooth"},
    "robust-off": {"control.gains.robust": "off"},
    "residue-elapsed": {"control.gains.residue_window": "elapsed"},
    "boundary-layer": {"control.gains.boundary_layer": 0.01},
    "friction-known": {"control.gains.friction": "known"},
    "friction-none": {"control.gains.friction": "none"},
    "friction-sign-dqr": {"control.gains.friction_sign": "dqr"},
    "lookahead": {"loop.delay": 1, "control.gains.lookahead": 1},
    # the model prediction over the delay (L4): the commands in flight through the two-link design model (a 2 x 2 solve)
    "model-prediction": {"loop.delay": 2, "control.gains.lookahead": 2, "control.gains.prediction": "model"},
    # the largest lookahead the law allows (MAX_SENT = 8 commands in flight: every slot of the C's sent buffer used)
    "model-prediction-max": {"loop.delay": MAX_SENT, "control.gains.lookahead": MAX_SENT, "control.gains.prediction": "model"},
    # every buffer at once at its largest: p = 3 and r = 3 (the basis, the estimates, the projection's rows) with the
    # model prediction over MAX_SENT samples
    "largest": {"loop.delay": MAX_SENT, "control.gains.lookahead": MAX_SENT, "control.gains.prediction": "model",
                "control.gains.order": {"p1": 3, "p2": 3, "p3": 3}, "control.gains.gamma.p1": [1.0, 10.0, 100.0],
                "control.gains.gamma.p2": [1.0, 10.0, 100.0], "control.gains.gamma.p3": [1.0, 10.0, 100.0],
                "control.gains.sets.p1": {"centre": [3.4, 0.0, 0.0], "half_width": [1.0, 5.0, 20.0]},
                "control.gains.sets.p2": {"centre": [0.4, 0.0, 0.0], "half_width": [0.3, 2.0, 20.0]},
                "control.gains.sets.p3": {"centre": [0.3, 0.0, 0.0], "half_width": [0.2, 2.0, 20.0]},
                "control.gains.disturbance_order": 3, "control.gains.gamma.d1": [100.0, 1000.0, 1e4],
                "control.gains.gamma.d2": [100.0, 1000.0, 1e4],
                "control.gains.sets.d1": {"centre": [0.0, 0.0, 0.0], "half_width": [60.0, 500.0, 5000.0]},
                "control.gains.sets.d2": {"centre": [0.0, 0.0, 0.0], "half_width": [60.0, 500.0, 5000.0]}},
    "q-not-whole": {"control.gains.q_exponent": 5.5},
    # the sets tight and the gains high: the estimates reach the boundary, the metric projection (b) acts (checked below)
    "projection-safeguard": {"control.gains.gamma": {"p1": [50.0, 500.0], "p2": [50.0, 500.0], "p3": [50.0], "fv1": [1.0],
                                                     "fc1": [1.0], "fv2": [1.0], "fc2": [1.0], "d1": [1e4, 1e5], "d2": [1e4, 1e5]},
                             "control.gains.sets.p1": {"centre": [3.4, 0.0], "half_width": [0.05, 0.2]},
                             "control.gains.sets.d1": {"centre": [0.0, 0.0], "half_width": [5.0, 20.0]}},
    "faults": {"loop.position_noise": 1e-4, "loop.spike_probability": 0.01, "loop.spike_size": 0.01,
               "loop.dropout_probability": 0.05, "loop.counts_per_rev": 100000, "loop.velocity": "difference"},
}


@pytest.mark.filterwarnings("ignore::UserWarning")  # a true value outside its set, a bound exceeded: warned, run anyway
@pytest.mark.parametrize("variant", VARIANTS)
def test_law_options_on_the_two_link_model(monkeypatch, build_dir, variant):
    sc = with_settings(two_link_same_model(), VARIANTS[variant])
    sc = dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=4.0, settle_time=1.0))
    ref = same_in_loop(monkeypatch, build_dir, sc)
    if variant in ("model-prediction-max", "largest"):  # a run that ends well, every sent slot used for 4 s
        assert ref.status == "ok", ref.message
    if variant == "projection-safeguard":
        from tvadapt.equations._projection import projection_function
        D = build_design(sc, None, sc.plant)
        worst = max(projection_function(th[D.group == g], D.centre[D.group == g], D.half_width[D.group == g], D.eps[g],
                                        D.q_exp[g]) for th in ref.theta[::10] for g in range(len(D.group_names)))
        assert worst > 0.999, f"the estimates never reached the set's boundary (max P = {worst}): the case does not test (b)"


@pytest.mark.filterwarnings("ignore::UserWarning")  # the faults exceed the declared bound c_r: warned, run anyway
def test_controller_step_and_the_c_step_agree_bitwise(build_dir):
    """The C's own step (its desired trajectory from its sines, as Controller.step) against tvadapt's compiled
    Controller.step, fed the measurements of a closed-loop run with faults; then a NaN measurement: both refuse it
    (tvadapt raises ValueError, the C returns 0) and neither changes its state, and the next step agrees again."""
    sc = with_settings(tvadapt.scenario("paper-two-link"), VARIANTS["faults"] | {"loop.duration": 1.0})
    run = tvadapt.simulate(sc)
    ctl = tvadapt.make_controller(sc)
    assert ctl.compiled
    c = law(build_dir, sc)
    c.reset()
    for k in range(run.t.shape[0]):
        tau = ctl.step(float(run.t[k]), run.q_meas[k], run.dq_meas[k])
        r, tau_c, th_c, _ = c.step(run.t[k], run.q_meas[k], run.dq_meas[k])
        assert r == 1
        np.testing.assert_array_equal(tau_c, tau, err_msg=f"torque at sample {k}")
        np.testing.assert_array_equal(th_c, ctl.state.theta, err_msg=f"estimates at sample {k}")
    before = ctl.state.theta.copy()
    for bad in ([np.nan, 0.0], [0.0, np.inf]):
        with pytest.raises(ValueError, match="finite"):
            ctl.step(1.0, np.array(bad), np.zeros(2))
        r, tau_c, th_c, _ = c.step(1.0, np.array(bad), np.zeros(2))
        assert r == 0 and np.all(tau_c == -12345.0), "a refused step writes no torque"
        np.testing.assert_array_equal(th_c, before)
    r, tau_c, th_c, _ = c.step(1.0, run.q_meas[-1], run.dq_meas[-1])
    np.testing.assert_array_equal(tau_c, ctl.step(1.0, run.q_meas[-1], run.dq_meas[-1]))


def test_the_harness_sees_a_one_ulp_change(monkeypatch, build_dir):
    """The comparison can fail: the export with Kv one ulp larger gives a different run."""
    sc = tvadapt.scenario("paper-two-link-ideal")
    design = build_design(sc, None, sc.plant)
    bumped = dataclasses.replace(design, Kv=np.nextafter(design.Kv, np.inf))
    ex = export_design(bumped, "bumped")
    c = Law(compile_export(ex, build_dir), ex)
    ref = tvadapt.simulate(dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=1.0)), engine="compiled")
    got = c_run(monkeypatch, c, dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=1.0)))
    with pytest.raises(AssertionError, match="differs first"):
        assert_same_run(ref, got, "bumped")


def test_the_command_writes_header_and_source(tmp_path, capsys):
    from tvadapt._cli import main
    assert main(["export", "paper-single-link", "--controller", "slotine-li", "--prefix", "sl", "--out", str(tmp_path)]) == 0
    h, c = (tmp_path / "sl.h").read_text(), (tmp_path / "sl.c").read_text()
    assert "int sl_step(sl_state *st, double t, const double *q, const double *dq, double *tau);" in h
    assert "tvadapt export paper-single-link --controller slotine-li --prefix sl" in h
    assert "#include <math.h>" in c and c.count("#include") == 2, "only <math.h> and the export's own header"
    assert main(["export", "paper-single-link", "--prefix", "Not-C", "--out", str(tmp_path)]) == 2
    assert "--prefix" in capsys.readouterr().err
    assert main(["export", "paper-single-link", "--set", "control.gains.Kv=[123.25]", "--prefix", "kv", "--out", str(tmp_path)]) == 0
    assert f"static const double tva_Kv[1] = {{{(123.25).hex()}}};" in (tmp_path / "kv.c").read_text()


EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "c"


def _sanitizers_work(d: Path) -> bool:
    (d / "probe.c").write_text("int main(void) { return 0; }\n")
    done = subprocess.run([CC, "-fsanitize=address,undefined", "-o", str(d / "probe"), str(d / "probe.c")], capture_output=True)
    return done.returncode == 0 and subprocess.run([str(d / "probe")], capture_output=True).returncode == 0


@pytest.mark.filterwarnings("ignore::UserWarning")  # the faults exceed the declared bound c_r: warned, run anyway
def test_sanitizer_run_over_a_faulted_closed_loop(tmp_path):
    """examples/c/main.c and the export compiled with -fsanitize=address,undefined (every finding fatal), fed a whole
    closed-loop run (2 s) of paper-two-link with noise, spikes, drop-outs and a coarse resolver, then a NaN and an inf
    measurement and finite absurd ones (q = 1e300, dq = 1e200: refused for their result, tests/test_poison.py): no
    finding, and every torque is tvadapt's commanded torque of that run, bit for bit; the refused
    samples give NaN torques (main.c's documented output) and the sample after them goes on from the same state."""
    if not _sanitizers_work(tmp_path):
        pytest.skip(f"{CC} cannot build and run a program with -fsanitize=address,undefined here")
    sc = with_settings(tvadapt.scenario("paper-two-link"), VARIANTS["faults"] | {"loop.duration": 2.0})
    run = tvadapt.simulate(sc)
    assert run.status == "ok" and run.q_meas.shape[0] == 1000
    rows = np.column_stack([run.t, run.q_meas, run.dq_meas])
    last = rows[-1].copy()
    refused = []
    for k, v in ((1, np.nan), (3, np.inf), (1, 1e300), (3, 1e200)):
        r = last.copy()
        r[k] = v
        refused.append(r)
    rows = np.vstack([rows, refused, last])
    (tmp_path / "measurements.txt").write_text("".join(" ".join(f"{v:.17g}" for v in r) + "\n" for r in rows))
    ex = export_design(build_design(sc, None, sc.plant), "arm")
    (tmp_path / "arm.h").write_text(ex.header)
    (tmp_path / "arm.c").write_text(ex.source)
    exe = tmp_path / "controller"
    cmd = [CC, *FLAGS, "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-I", str(tmp_path), "-o", str(exe),
           str(EXAMPLE / "main.c"), str(tmp_path / "arm.c"), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True)
    done = subprocess.run([str(exe), str(tmp_path / "measurements.txt")], capture_output=True, text=True,
                          # the environment kept: the C and tvadapt's kernel must call the same libm variants (GLIBC_TUNABLES
                          # of make test's baseline-CPU arithmetic) to agree to the last bit
                          env=dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0", UBSAN_OPTIONS="print_stacktrace=1"))
    assert done.returncode == 0 and done.stderr == "", done.stderr
    tau = np.array([[float(x) for x in line.split()] for line in done.stdout.splitlines()])
    N = run.t.shape[0]
    np.testing.assert_array_equal(tau[:N], run.tau_cmd)
    assert np.isnan(tau[N:N + 4]).all()
    ctl = tvadapt.make_controller(sc)
    for r in rows[:N]:
        ctl.step(float(r[0]), r[1:3].copy(), r[3:5].copy())
    np.testing.assert_array_equal(tau[N + 4], ctl.step(float(last[0]), last[1:3].copy(), last[3:5].copy()))


@pytest.mark.skipif(shutil.which("make") is None, reason="no make on PATH")
def test_the_c_example_as_its_readme_says(tmp_path):
    """examples/c/README.md's three commands (the export in-process), then `make check`: the torques main.c writes
    are the recorded ones of tvadapt's Controller.step, to the last bit (record.py wrote them)."""
    from tvadapt._cli import main
    d = tmp_path / "c"
    shutil.copytree(EXAMPLE, d, ignore=shutil.ignore_patterns("controller", "torques.txt", "arm.*"))
    assert main(["export", "paper-two-link", "--prefix", "arm", "--out", str(d)]) == 0
    subprocess.run(["make", "-C", str(d), "controller", f"CC={CC}"], check=True, capture_output=True)
    done = subprocess.run(["make", "-C", str(d), "check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "equal to tvadapt's step" in done.stdout
