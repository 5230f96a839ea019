"""The compiled engine is the uncompiled core, bit for bit; the new [loop] faults and divergence.

Bitwise equality between ``engine="compiled"`` (numba) and ``engine="python"`` (the same kernel
functions run by Python) is exact, not a tolerance: both execute the same IEEE operations in the
same order (scalar loops, no BLAS, float exponents, fastmath off, libm's sin/cos on both sides).
Runs are shortened to keep the Python side fast; the interval resets, the projection's active
branch and the friction sign changes all occur within them.
"""

import dataclasses

import numpy as np
import pytest

import tvadapt
from conftest import shortened
from tvadapt._errors import ScenarioError
from tvadapt.scenarios._io import with_settings

numba = pytest.importorskip("numba")

FIELDS = ("t", "t0", "q", "dq", "q_meas", "dq_meas", "qd", "dqd", "tau", "tau_cmd", "robust", "s", "theta",
          "phi_hat", "d_hat", "phi_true", "d_true", "V")


def assert_same(a, b):
    assert (a.status, a.message, a.complete) == (b.status, b.message, b.complete)
    for k in FIELDS:
        x, y = getattr(a, k), getattr(b, k)
        if x is None:
            assert y is None, k
            continue
        np.testing.assert_array_equal(x, y, err_msg=k)
        assert x.shape == y.shape, k


@pytest.mark.parametrize("name", tvadapt.builtin_names())
@pytest.mark.parametrize("controller", tvadapt.CONTROLLER_NAMES)
def test_compiled_equals_uncompiled_bitwise(name, controller):
    sc = shortened(name, duration=0.04, settle=0.01)
    from tvadapt.controllers import family
    if family(controller).needs_own_gains:
        try:
            from tvadapt.controllers._build import build_design
            build_design(sc, controller)
        except ScenarioError as exc:  # a scenario need not carry this controller's gains (Family.needs_own_gains)
            pytest.skip(str(exc))
    assert_same(tvadapt.simulate(sc, controller, engine="compiled"), tvadapt.simulate(sc, controller, engine="python"))


@pytest.mark.parametrize("settings", [
    {"loop.delay": 2, "loop.velocity_cutoff": 200.0},
    {"control.gains.reset": "hold", "control.gains.interval": 0.006, "control.gains.residue_window": "elapsed"},
    {"control.gains.reset": "restart", "control.gains.interval": 0.004, "control.gains.boundary_layer": 0.01},
    {"loop.position_noise": 1e-4, "loop.spike_probability": 0.05, "loop.spike_size": 0.01,
     "loop.dropout_probability": 0.2, "loop.rate_limit": [20000.0, 5000.0]},
    {"loop.mode": "continuous", "loop.duration": 0.01},
])
# its delay, noise and spikes make the torque jump: the run says the declared c_r of paper-two-link is exceeded
@pytest.mark.filterwarnings("ignore::tvadapt._errors.BoundExceededWarning")
def test_compiled_equals_uncompiled_with_every_loop_option(settings):
    sc = with_settings(shortened("paper-two-link", duration=0.04, settle=0.01), settings)
    assert_same(tvadapt.simulate(sc, engine="compiled"), tvadapt.simulate(sc, engine="python"))


@pytest.mark.parametrize("controller, settings", [
    ("taylor-adaptive", {"loop.delay": 1, "control.gains.lookahead": 1}),
    ("taylor-adaptive", {"control.gains.lookahead": 2, "control.gains.interval": 0.006, "control.gains.residue_window": "elapsed"}),
    ("slotine-li-bias", {"loop.delay": 2, "control.gains.lookahead": 2}),
    ("slotine-li-bias-rate", {"loop.delay": 1, "control.gains.lookahead": 1}),
    ("pd-ff", {"control.gains.lookahead": 1}),
    ("taylor-adaptive", {"control.gains.reset": "smooth"}),
    ("taylor-adaptive", {"loop.delay": 2, "control.gains.lookahead": 2, "control.gains.prediction": "model"}),
    ("slotine-li-bias", {"loop.delay": 1, "control.gains.lookahead": 1, "control.gains.prediction": "model"}),
    ("taylor-adaptive", {"control.gains.reset": "smooth", "control.gains.interval": 0.004, "control.gains.lookahead": 1}),
])
# the variants' torque jumps at resets and with lookahead exceed the declared c_r of these short runs: the run says so
@pytest.mark.filterwarnings("ignore::tvadapt._errors.BoundExceededWarning")
def test_compiled_equals_uncompiled_with_the_law_variants(controller, settings):
    sc = with_settings(shortened("paper-two-link", duration=0.04, settle=0.01), settings)
    assert_same(tvadapt.simulate(sc, controller, engine="compiled"), tvadapt.simulate(sc, controller, engine="python"))


def test_engine_matches_the_reference_step_and_integrator():
    """Independent of the kernel's loop: replaying the logged measurements through law.step
    gives the logged commands exactly, and one sample of the plant integrated by
    tvadapt.simulation._integrate (the reference RK4 on Plant.acceleration) reproduces the next logged state
    to round-off (1e-12 relative: the reference sums its 2x2 products through BLAS)."""
    from tvadapt.controllers._design import init_state
    from tvadapt.simulation._integrate import integrate_held
    from tvadapt.simulation._step import step
    sc = shortened("paper-single-link", duration=0.05)
    r = tvadapt.simulate(sc)
    st = init_state(r.design)
    for k in range(r.t.shape[0]):
        tau, st, _ = step(r.design, st, r.t[k], r.q_meas[k], r.dq_meas[k])
        np.testing.assert_array_equal(tau, r.tau_cmd[k])
    plant = sc.plant
    for k in range(0, r.t.shape[0] - 1, 5):
        q, dq = integrate_held(plant, r.t[k], r.q[k], r.dq[k], r.tau[k], sc.loop.Ts, 4)
        np.testing.assert_allclose(q, r.q[k + 1], rtol=1e-12)
        np.testing.assert_allclose(dq, r.dq[k + 1], rtol=1e-12, atol=1e-12)


def test_faults_are_reproducible_and_do_what_they_say():
    base = shortened("paper-single-link", duration=0.2)
    clean = tvadapt.simulate(base)
    sc = with_settings(base, {"loop.position_noise": 1e-3})
    a, b = tvadapt.simulate(sc), tvadapt.simulate(sc)
    np.testing.assert_array_equal(a.q_meas, b.q_meas)  # the same seed, the same draws
    err = a.q_meas - a.q
    assert 0.8e-3 < err.std() < 1.2e-3  # 100 samples of N(0, 1e-3): the std within 20 %
    other = tvadapt.simulate(dataclasses.replace(sc, seed=1))
    assert not np.array_equal(other.q_meas, a.q_meas)
    # spikes: +-spike_size exactly, on about the given fraction of samples (100 samples, p = 0.2)
    sp = tvadapt.simulate(with_settings(base, {"loop.spike_probability": 0.2, "loop.spike_size": 0.05}))
    dev = sp.q_meas - sp.q
    hits = np.abs(dev) > 0
    assert set(np.round(np.abs(dev[hits]), 12)) == {0.05}
    assert 5 <= hits.sum() <= 40
    # drop-out: where a command is lost the applied torque repeats the previous one
    dr = tvadapt.simulate(with_settings(base, {"loop.dropout_probability": 0.3}))
    held = np.all(dr.tau[1:] == dr.tau[:-1], axis=1)
    assert 10 <= held.sum() <= 55
    assert not np.array_equal(dr.tau, dr.tau_cmd)
    # rate limit: the applied torque moves at most rate * Ts per sample (from 0 before the start)
    rl = tvadapt.simulate(with_settings(base, {"loop.rate_limit": [2000.0]}))
    steps = np.abs(np.diff(np.vstack([np.zeros((1, 1)), rl.tau]), axis=0))
    assert steps.max() <= 2000.0 * sc.loop.Ts * (1 + 1e-12)
    assert np.any(np.abs(clean.tau - rl.tau) > 1.0)


def test_leaving_a_state_limit_diverges_with_time_and_values():
    sc = with_settings(shortened("paper-single-link", duration=0.5), {"loop.velocity_limit": [1.0]})
    r = tvadapt.simulate(sc)
    assert r.status == "diverged" and not r.complete
    assert "velocity_limit" in r.message and "t = " in r.message and "dq = " in r.message
    assert r.t.shape[0] < 250 and np.all(np.isfinite(r.q))
    sc = with_settings(shortened("paper-single-link", duration=0.5), {"loop.position_limit": 0.1})
    r = tvadapt.simulate(sc)
    assert r.status == "diverged" and "position_limit" in r.message
    # the run is cut at the first sample after which |q| > 0.1: q_d = 0.5 sin(pi t) gets there at t ~ 0.064 s
    assert 0.05 < r.t[-1] < 0.08


def test_non_finite_state_diverges_in_both_engines():
    sc = with_settings(shortened("paper-single-link", duration=0.2), {"control.gains.Kv": [1e12]})
    a, b = tvadapt.simulate(sc, engine="compiled"), tvadapt.simulate(sc, engine="python")
    assert a.status == "diverged" and not a.complete
    assert_same(a, b)


@pytest.mark.parametrize("key, value, words", [
    ("loop.position_noise", -1.0, "position_noise: must be >= 0"),
    ("loop.spike_probability", 1.5, "spike_probability: must be a probability"),
    ("loop.spike_probability", 0.1, "spike_size: must be > 0"),
    ("loop.dropout_probability", 1.0, "dropout_probability: must be a probability per sample, 0 <= p < 1"),
    ("loop.rate_limit", [1.0, 2.0, 3.0], "rate_limit: needs one value > 0"),
    ("loop.position_limit", [-1.0], "position_limit[0]: must be > 0"),
    ("loop.velocity_limit", [0.0], "velocity_limit[0]: must be > 0"),
])
def test_bad_fault_settings_are_one_line_errors(key, value, words):
    """Refused as the scenario is read (scenarios.validate checks the fault keys), before any run."""
    with pytest.raises(ScenarioError) as exc:
        with_settings(shortened("paper-single-link", duration=0.01), {key: value})
    assert words in str(exc.value) and "\n" not in str(exc.value)


def test_a_model_that_does_not_compile_falls_back_with_a_note(capsys, monkeypatch):
    """A model whose functions are not plain functions (e.g. bound to a C++ library) runs uncompiled."""
    from tvadapt.models import SingleLink
    from tvadapt.simulation._engines import kernel_for

    class Opaque(SingleLink):
        name = "opaque"

        def mass_matrix(self, q, phi):  # a method, not a plain function
            return SingleLink.mass_matrix(q, phi)

    K = kernel_for(Opaque(), SingleLink(), "auto")
    assert not K.compiled
    err = capsys.readouterr().err
    assert "not a plain function" in err and "uncompiled" in err and err.count("\n") == 1
    monkeypatch.setitem(tvadapt.models.MODELS, "opaque", Opaque)
    sc = with_settings(shortened("paper-single-link", duration=0.02), {"plant.model": "opaque"})
    r = tvadapt.simulate(sc)
    ref = tvadapt.simulate(shortened("paper-single-link", duration=0.02), engine="python")
    assert_same(r, ref)


def test_realtime_step_is_compiled_equals_law_step_and_does_not_allocate_python_objects():
    """make_controller(...).step is the compiled kernel, bitwise equal to law.step on random
    measurements across interval resets; in steady state a call allocates only the returned
    torque array on the Python side (tracemalloc over 2000 calls: no growth, a peak of one call's objects)."""
    import tracemalloc

    from tvadapt.controllers._design import init_state
    from tvadapt.simulation._step import step
    rng = np.random.default_rng(4)
    ctrl = tvadapt.make_controller("paper-two-link")
    assert ctrl.compiled
    D = ctrl.design
    st = init_state(D)
    for k in range(300):
        t = k * D.Ts
        q, dq = rng.normal(size=2) * 0.3, rng.normal(size=2)
        tau, st, _ = step(D, st, t, q, dq)
        np.testing.assert_array_equal(ctrl.step(t, q, dq), tau)
        np.testing.assert_array_equal(ctrl.state.theta, st.theta)
    q, dq = np.zeros(2), np.ones(2)
    for k in range(200):
        ctrl.step(k * D.Ts, q, dq)
    tracemalloc.start()
    start, _ = tracemalloc.get_traced_memory()
    for k in range(2000):
        ctrl.step(k * D.Ts, q, dq)
    end, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert end - start < 1024  # nothing kept across 2000 calls (no leak, no growing cache)
    # at any time only one call's few small objects: 2000 retained results alone would be >= 224 kB
    assert peak - start < 16384
    with pytest.raises(ValueError, match="finite"):
        ctrl.step(0.0, [np.nan, 0.0], [0.0, 0.0])


def test_the_design_data_is_one_field_table():
    """engine.pack.DESIGN_FIELDS is the one description of the design data: the named tuple's fields are its names
    in its order, kernel.design_view's generated source reads each from its kind's buffer at its header's offset
    (FLAT_HEADER k), and a Design value of the wrong dimension for its kind is refused naming the field."""
    import dataclasses

    from tvadapt.controllers._build import build_design
    from tvadapt.engine import _pack as pack
    assert pack.DesignArrays._fields == tuple(f.name for f in pack.DESIGN_FIELDS)
    lines = [ln.strip() for ln in pack.design_view_source().splitlines() if "  # " in ln]
    assert [ln.rsplit("  # ", 1)[1] for ln in lines] == [f.name for f in pack.DESIGN_FIELDS]
    for k, (f, ln) in enumerate(zip(pack.DESIGN_FIELDS, lines, strict=True)):
        buf = "I" if f.kind in (pack.IVEC, pack.INT, pack.BOOL) else "F"
        h = pack.FLAT_HEADER * k
        start = {pack.FMAT: f"matrix_view(vector_view({buf}, I[{h}], I[{h + 1}] * I[{h + 2}]), I[{h + 1}], I[{h + 2}])",
                 pack.IVEC: f"vector_view({buf}, I[{h}], I[{h + 1}])", pack.FVEC: f"vector_view({buf}, I[{h}], I[{h + 1}])",
                 pack.BOOL: f"{buf}[I[{h}]] != 0"}.get(f.kind, f"{buf}[I[{h}]]")
        assert ln == f"{start},  # {f.name}", f.name
    D = build_design(tvadapt.scenario("paper-single-link"))
    bad = dataclasses.replace(D, Kv=np.array([[1.0]]))
    with pytest.raises(ValueError, match="Design field Kv: a fvec needs 1 dimension"):
        pack.design_arrays(bad)


@pytest.mark.parametrize("name", tvadapt.builtin_names())
def test_flat_design_rebuilds_the_design_arrays_exactly(name):
    """The real-time step's flat buffers (engine.pack.flat_design) give back every DesignArrays field,
    value, dtype and shape, through kernel.design_view (run here by Python), and the state views share
    the state buffer (so Controller.state reads what the compiled step writes)."""
    from tvadapt.controllers._build import build_design
    from tvadapt.engine import _kernel as kernel
    from tvadapt.engine._pack import design_arrays, flat_design, flat_state
    sc = tvadapt.scenario(name)
    D = build_design(sc, None, sc.plant)
    A = design_arrays(D)
    B = kernel.design_view(*flat_design(A))
    assert B._fields == A._fields
    for f, a, b in zip(A._fields, A, B, strict=True):
        if isinstance(a, np.ndarray):
            assert (b.dtype, b.shape) == (a.dtype, a.shape), f
            np.testing.assert_array_equal(b, a, err_msg=f)
        else:
            assert type(bool(b) if isinstance(a, bool) else b).__name__ in ("bool", "bool_", "int", "int64", "float", "float64"), f
            assert b == a and (isinstance(a, bool) == isinstance(b, (bool, np.bool_))), f
    S, C, R = flat_state(D)
    V = kernel.state_view(S, C, A)
    for f, r, v in zip(R._fields, R, V, strict=True):
        np.testing.assert_array_equal(r, v, err_msg=f)
        assert np.shares_memory(r, S if f != "count" else C) and np.shares_memory(v, S if f != "count" else C), f
    np.testing.assert_array_equal(R.theta, A.theta0)


def test_realtime_step_takes_any_array_like_and_rejects_bad_input_in_one_line():
    """The fast path (float64 vectors) and the converting path (lists, ints, float32, strided views) give the
    same torques; wrong lengths and non-finite values are one-line ValueErrors that leave the state."""
    c1, c2 = tvadapt.make_controller("paper-two-link"), tvadapt.make_controller("paper-two-link")
    big = np.array([[0.1, 9.0], [-0.2, 9.0]])
    for k in range(50):
        t = k * c1.Ts
        a = c1.step(t, np.array([0.1, -0.2]), np.array([0.5, 0.25]))
        b = c2.step(0 if k == 0 else t, big[:, 0] if k % 2 else [0.1, -0.2], np.array([0.5, 0.25], np.float32))
        np.testing.assert_array_equal(a, b)  # 0.25 and 0.5 are exact in float32
    theta = c1.state.theta.copy()
    for q, dq in (([0.0], [0.0, 0.0]), (np.zeros(3), np.zeros(2)), (np.zeros((2, 1)), np.zeros(2))):
        with pytest.raises(ValueError, match="2 entries"):
            c1.step(1.0, q, dq)
    with pytest.raises(ValueError, match="finite"):
        c1.step(np.inf, np.zeros(2), np.zeros(2))
    np.testing.assert_array_equal(c1.state.theta, theta)


def test_the_compiled_kernel_runs_without_numbas_runtime():
    """numba-runtime allocations (NUMBA_NRT_STATS, in a subprocess since numba reads it at start-up): the kernel is
    compiled without the runtime (engine.build, ``_nrt=False``), so 1000 steady-state calls of the compiled step
    (estimates at their sets' boundary, interval resets at every sample) and a whole compiled run of the loop allocate
    and free nothing, not even the record numba's dispatcher makes per array argument when it unboxes it; an empty
    compiled function with the runtime, taking the same ten arguments, does allocate (nine arrays): the statistics
    count."""
    import os
    import subprocess
    import sys
    code = ("import numpy as np, numba, tvadapt; from numba.core.runtime import rtsys; c = tvadapt.make_controller('paper-two-link'); "
            "empty = numba.njit(lambda F, I, S, C, t, q, dq, tau, fns, des: 1); "
            "q, dq, tau, des = np.array([0.01, 0.0]), np.array([1.5, 0.0]), np.empty(2), np.empty((0, 0)); "
            "f = c._step; [f(c._F, c._I, c._S, c._C, k * c.Ts, q, dq, tau, c._fns, des) for k in range(100)]; "
            "empty(c._F, c._I, c._S, c._C, 0.0, q, dq, tau, c._fns, des); "
            "from tvadapt.scenarios._io import with_settings; "
            "sc = with_settings(tvadapt.scenario('paper-two-link-ideal'), ['loop.duration=0.5']); tvadapt.simulate(sc); "
            "a = rtsys.get_allocation_stats(); [f(c._F, c._I, c._S, c._C, k * c.Ts, q, dq, tau, c._fns, des) for k in range(1000)]; "
            "r = tvadapt.simulate(sc, engine='compiled'); "
            "b = rtsys.get_allocation_stats(); [empty(c._F, c._I, c._S, c._C, k * c.Ts, q, dq, tau, c._fns, des) for k in range(1000)]; "
            "e = rtsys.get_allocation_stats(); "
            "print(b.alloc - a.alloc, b.free - a.free, e.alloc - b.alloc, f(c._F, c._I, c._S, c._C, 1.0, q, dq, tau, c._fns, des), "
            "int(r.complete))")
    res = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, NUMBA_NRT_STATS="1"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    alloc, free, empty, done, complete = map(int, res.stdout.split())
    assert done == 1 and complete == 1
    assert empty == 9000
    assert alloc == 0 and free == 0


@pytest.mark.parametrize("controller, settings", [
    ("taylor-adaptive", {"control.gains.lookahead": 2, "control.gains.reset": "smooth", "control.gains.interval": 0.006}),
    ("slotine-li-bias-rate", {"control.gains.lookahead": 1}),
])
def test_realtime_step_with_the_law_variants_is_law_step(controller, settings):
    """The compiled real-time step with lookahead (the desired trajectory read k samples ahead), the
    smooth boundary rule and the bias-rate ablation: bitwise law.step, across interval boundaries."""
    from tvadapt.controllers._design import init_state
    from tvadapt.simulation._step import step
    rng = np.random.default_rng(5)
    ctrl = tvadapt.make_controller(with_settings(tvadapt.scenario("paper-two-link"), settings), controller)
    assert ctrl.compiled
    D = ctrl.design
    st = init_state(D)
    for k in range(60):
        t = k * D.Ts
        q, dq = rng.normal(size=2) * 0.3, rng.normal(size=2)
        tau, st, _ = step(D, st, t, q, dq)
        np.testing.assert_array_equal(ctrl.step(t, q, dq), tau)
        np.testing.assert_array_equal(ctrl.state.theta, st.theta)


def test_rare_paths_compiled_apart_equal_python_bitwise():
    """The projection's rare paths (a point outside its set; groups not stored contiguously) are compiled apart as C
    functions the kernel calls through slots (engine._fnptr.APART). The kernel's compiled projection step and clip,
    on interleaved groups pushed far outside their sets, equal equations._projection's run by Python bit for bit."""
    pytest.importorskip("numba")
    from tvadapt.engine import _build as build
    from tvadapt.equations import _projection as P
    K = build.generic_kernel(True)
    K.apart_addresses()
    ns = build._module("tvadapt.engine._kernel_compiled").__dict__
    rng = np.random.default_rng(7)
    N = 7
    group = np.array([0, 1, 0, 2, 1, 0, 2], dtype=np.int64)  # interleaved: the gathered paths
    gamma = rng.uniform(0.5, 5.0, N)
    centre = rng.normal(0.0, 1.0, N)
    half_width = rng.uniform(0.5, 2.0, N)
    eps, q = np.array([0.1, 0.2, 0.1]), np.array([8.0, 4.0, 2.0])
    for scale in (0.5, 3.0, 50.0):  # inside, outside, far outside
        theta = centre + scale * half_width * rng.uniform(-1, 1, N)
        step = scale * half_width * rng.normal(0.0, 1.0, N)
        want = P.project_step_into(theta, step, gamma, centre, half_width, eps, q, group, 3, np.empty(N),
                                   np.empty((P.PROJECT_WORK_ROWS, N)))
        got = ns["project_step_into"](theta, step, gamma, centre, half_width, eps, q, group, 3, np.empty(N),
                                      np.empty((P.PROJECT_WORK_ROWS, N)))
        assert np.array_equal(got, want), scale
        want = P.clip_to_set_into(theta + step, gamma, centre, half_width, eps, q, group, 3, np.empty(N),
                                  np.empty((P.PROJECT_WORK_ROWS, N)))
        got = ns["clip_to_set_into"](theta + step, gamma, centre, half_width, eps, q, group, 3, np.empty(N),
                                     np.empty((P.PROJECT_WORK_ROWS, N)))
        assert np.array_equal(got, want), scale
    contiguous = np.array([0, 0, 0, 1, 1, 2, 2], dtype=np.int64)  # and the outside path on contiguous groups
    theta = centre + 20.0 * half_width
    want = P.clip_to_set_into(theta, gamma, centre, half_width, eps, q, contiguous, 3, np.empty(N),
                              np.empty((P.PROJECT_WORK_ROWS, N)))
    got = ns["clip_to_set_into"](theta, gamma, centre, half_width, eps, q, contiguous, 3, np.empty(N),
                                 np.empty((P.PROJECT_WORK_ROWS, N)))
    assert np.array_equal(got, want) and P.projection_function(got[:3], centre[:3], half_width[:3], 0.1, 8.0) <= 1.0 + 1e-12
