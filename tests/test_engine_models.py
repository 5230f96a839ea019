"""The generic kernel: one compiled function for every model; the models' ``_into`` forms and C functions; the notice.

Equality here is exact (``assert_array_equal``), not a tolerance: an ``_into`` form is the function's own
statements writing into a given array, and the compiled C function is the same source compiled with
fastmath off (numba and NumPy call the same libm for sin and cos on this platform, which the bitwise
compiled/uncompiled tests of tests/test_engine.py rely on too).
"""

import io
import textwrap
import time

import numpy as np
import pytest

import tvadapt
from conftest import shortened
from tvadapt.engine import _models as models
from tvadapt.engine import _notice as notice
from tvadapt.models import SingleLink, TwoLink, get_model

numba = pytest.importorskip("numba")


def _inputs(model, rng):
    n, m = model.n, model.m
    return {"q": rng.uniform(-3, 3, n), "dq": rng.uniform(-5, 5, n), "dqr": rng.uniform(-5, 5, n),
            "ddqr": rng.uniform(-50, 50, n), "x": rng.uniform(-5, 5, n), "phi": rng.uniform(0.1, 3.0, m)}


ARGS = {"mass_matrix": ("q", "phi"), "coriolis_matrix": ("q", "dq", "phi"), "gravity": ("q", "phi"),
        "regressor": ("q", "dq", "dqr", "ddqr"), "inertia_regressor": ("q", "x")}


@pytest.mark.parametrize("make", [SingleLink, TwoLink, lambda: get_model("filling-arm")], ids=["single", "two", "filling"])
def test_into_forms_and_c_functions_equal_the_model_functions(make, rng):
    """Each of the five functions: its Python ``_into`` form and its compiled C function (called through its
    address, as the kernel calls it) write exactly what the function returns, on random states."""
    from tvadapt.engine import _fnptr as fnptr
    model = make()
    py = models.model_functions(model, compiled=False)
    c = models.model_functions(model, compiled=True)
    fnptr.register()

    @numba.njit
    def through(addr, a, b, c_, d, out, arity):
        if arity == 3:
            fnptr.call3(addr, a, b, out)
        elif arity == 4:
            fnptr.call4(addr, a, b, c_, out)
        else:
            fnptr.call5(addr, a, b, c_, d, out)

    for _ in range(5):
        x = _inputs(model, rng)
        for name, args in ARGS.items():
            want = np.asarray(getattr(model, name)(*(x[a] for a in args)), float)
            out = np.full(want.shape, np.nan)
            getattr(py, name)(*(x[a] for a in args), out)
            np.testing.assert_array_equal(out, want, err_msg=f"{model.name}.{name} (Python _into)")
            ins = [x[a] for a in args] + [np.empty(0)] * (4 - len(args))
            out_c = np.full(want.shape, np.nan)
            through(getattr(c, name), ins[0], ins[1], ins[2], ins[3], out_c, len(args) + 1)
            np.testing.assert_array_equal(out_c, want, err_msg=f"{model.name}.{name} (C function)")


@pytest.mark.parametrize("make", [SingleLink, TwoLink, lambda: get_model("filling-arm")], ids=["single", "two", "filling"])
def test_plant_terms_equal_the_three_functions(make, rng):
    """The plant's one call per RK4 stage (M, C and g together; compiled, its q read once from its own copy so that
    LLVM merges a sine and a cosine of one angle into one ``sincos``) writes exactly what mass_matrix,
    coriolis_matrix and gravity return: bitwise, Python and C."""
    from tvadapt.engine import _fnptr as fnptr
    model = make()
    n = model.n
    fnptr.register()

    @numba.njit
    def through(addr, q, dq, phi, M, C, g):
        fnptr.call6(addr, q, dq, phi, M, C, g)

    for compiled in (False, True):
        terms = models.model_functions(model, compiled=compiled).plant_terms
        for _ in range(20):
            x = _inputs(model, rng)
            M, C, g = np.full((n, n), np.nan), np.full((n, n), np.nan), np.full(n, np.nan)
            (through if compiled else terms)(*((terms,) if compiled else ()), x["q"], x["dq"], x["phi"], M, C, g)
            q_before = x["q"].copy()
            np.testing.assert_array_equal(M, model.mass_matrix(x["q"], x["phi"]), err_msg=f"M, compiled={compiled}")
            np.testing.assert_array_equal(C, model.coriolis_matrix(x["q"], x["dq"], x["phi"]), err_msg=f"C, compiled={compiled}")
            np.testing.assert_array_equal(g, np.asarray(model.gravity(x["q"], x["phi"]), float), err_msg=f"g, {compiled=}")
            np.testing.assert_array_equal(x["q"], q_before)


def test_into_source_rewrites_the_allocation_and_wraps_other_forms(tmp_path):
    import importlib.util
    path = tmp_path / "shapes_of_model_functions.py"
    path.write_text(textwrap.dedent("""
        import numpy as np

        def f(q, phi):
            M = np.empty((1, 1))
            M[0, 0] = phi[0] * q[0]
            return M

        def z(q, phi):
            return np.zeros(2)

        def two_returns(q, phi):
            if q[0] > 0:
                return np.ones(2)
            return np.zeros(2)
    """))
    spec = importlib.util.spec_from_file_location("shapes_of_model_functions", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    src = {name: models.into_source(getattr(mod, name)) for name in ("f", "z", "two_returns")}
    assert "M = _out" in src["f"] and "np.empty" not in src["f"] and "return" not in src["f"]
    assert "_out.fill(0.0)" in src["z"] and "np.zeros" not in src["z"]
    assert "_out[:] = two_returns(q, phi)" in src["two_returns"]  # another form: the wrapper copies its result
    q, phi = np.array([2.0]), np.array([3.0])
    for name, want in (("f", np.array([[6.0]])), ("z", np.zeros(2)), ("two_returns", np.ones(2))):
        ns = dict(vars(mod))
        exec(compile(src[name], f"<into {name}>", "exec"), ns)
        out = np.full(want.shape, np.nan)
        ns[f"{name}_into"](q, phi, out)
        np.testing.assert_array_equal(out, want)


def test_one_compiled_kernel_serves_every_model():
    """Issue 7: the kernel is not re-specialised per model. After compiled runs of every built-in scenario (five
    plant/design model pairs), each entry point has exactly one compiled signature, and every pair's engine holds
    the same kernel object."""
    from tvadapt.engine._build import _ENGINES, generic_kernel
    K = generic_kernel(True)
    for name in tvadapt.builtin_names():
        sc = shortened(name, duration=0.02, settle=0.0)
        if sc.plant_spec.simulator != "builtin":
            continue
        tvadapt.simulate(sc, engine="compiled")
        c = tvadapt.make_controller(sc)
        if c.compiled:
            n = c.design.open_loop.shape[0]
            c.step(0.0, np.zeros(n), np.zeros(n))
    assert len({(E.plant.name, E.design.name) for E in _ENGINES.values() if E.compiled}) >= 3
    assert all(E.kernel is K for E in _ENGINES.values() if E.compiled)
    assert len(K.run_loop.signatures) == 1, K.run_loop.signatures
    assert len(K.realtime_step_flat.signatures) == 1, K.realtime_step_flat.signatures


def test_the_engine_refuses_arrays_of_another_models_shapes():
    from tvadapt.controllers._build import build_design
    from tvadapt.engine._build import engine_for
    from tvadapt.engine._pack import design_arrays
    sc = tvadapt.scenario("paper-two-link")  # link 1 designed on the single-link model
    D = build_design(sc)
    E = engine_for(TwoLink(), TwoLink(), False)  # a design model of n = 2, m = 3
    with pytest.raises(ValueError, match="design model 'two-link': has n = 2, m = 3"):
        E.check(design_arrays(D))


def test_a_long_compile_says_what_and_where_and_a_short_one_is_silent(monkeypatch, capsys):
    monkeypatch.setattr(notice, "AFTER", 0.05)
    monkeypatch.delenv("TVADAPT_QUIET", raising=False)
    with notice.compiling("the model 'x'", "/some/cache", True):
        time.sleep(0.3)
    err = capsys.readouterr().err
    assert err.startswith("tvadapt: compiling the model 'x' (first use; cached in /some/cache) ...") and err.endswith(" s\n")
    assert err.count("\n") == 1  # one line
    with notice.compiling("the model 'y'", "/some/cache", True):
        pass
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("TVADAPT_QUIET", "1")
    with notice.compiling("the model 'z'", "/some/cache", True):
        time.sleep(0.2)
    assert capsys.readouterr().err == ""


def test_tvadapt_compile_reports_each_part(monkeypatch):
    from tvadapt.simulation._warm import warm
    log = io.StringIO()
    took = warm(log=log)  # the session's cache is warm: this loads
    from tvadapt.experiments._reproduce import have_robot_data
    models_ = "filling-arm, panda, single-link, two-link" if have_robot_data() else "filling-arm, single-link, two-link"
    from tvadapt.engine._build import ENTRIES
    assert ENTRIES[:3] == ("run_loop", "realtime_step_flat", "law_c") and all(e.startswith("apart_") for e in ENTRIES[3:])
    assert list(took) == [f"tvadapt's kernel ({', '.join(ENTRIES)})", f"models: {models_}"]
    assert all(v >= 0 for v in took.values())


def test_a_second_process_waits_for_the_first_ones_compile_and_says_so(tmp_path, monkeypatch, capsys):
    """The compile lock (one lock file per entry point): while another process holds it, a process that wants the
    same entry point waits, with the one-line notice, and goes on once it is released."""
    import subprocess
    import sys
    from types import SimpleNamespace

    from tvadapt.engine import _build as build
    K = SimpleNamespace(path=tmp_path / "kernel_test.py")
    holder = subprocess.Popen([sys.executable, "-c", (
        "import fcntl, sys, time; fh = open(sys.argv[1], 'a'); fcntl.flock(fh, fcntl.LOCK_EX); print('held', flush=True); "
        "time.sleep(1.5)"), str(tmp_path / "kernel_test.run_loop.lock")], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    monkeypatch.setattr(notice, "AFTER", 0.2)
    monkeypatch.delenv("TVADAPT_QUIET", raising=False)
    t = time.monotonic()
    with build._compile_lock(K, "run_loop"):
        waited = time.monotonic() - t
    holder.wait(timeout=30)
    holder.stdout.close()
    assert waited > 0.5  # it did wait for the holder
    assert "tvadapt: compiling tvadapt's kernel (run_loop) in another process; waiting for it" in capsys.readouterr().err


def test_the_second_compile_process_is_started_only_when_it_helps(tmp_path, monkeypatch):
    from types import SimpleNamespace

    from tvadapt.engine import _build as build
    started = []
    monkeypatch.setattr(build, "_BESIDE", [])
    monkeypatch.setattr("subprocess.Popen", lambda *a, **k: started.append(a[0]) or SimpleNamespace(poll=lambda: 0))
    monkeypatch.setattr("atexit.register", lambda f: None)
    K = SimpleNamespace(path=tmp_path / "kernel_k.py")
    (tmp_path / "__pycache__").mkdir()
    monkeypatch.setenv("TVADAPT_COMPILE_BESIDE", "0")
    assert not build.compile_beside(K, "run_loop")
    monkeypatch.delenv("TVADAPT_COMPILE_BESIDE")
    monkeypatch.setattr("os.cpu_count", lambda: 1)
    assert not build.compile_beside(K, "run_loop")
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    assert build.compile_beside(K, "run_loop")
    assert started[-1][-1] == "law_c,realtime_step_flat"  # the law first: the longest compile
    build._BESIDE.clear()
    for e in ("law_c", "realtime_step_flat"):  # both cached: nothing to start
        (tmp_path / "__pycache__" / f"kernel_k.{e}-1.py311.nbi").write_text("")
    assert not build.compile_beside(K, "run_loop")


def test_tvadapt_compile_skips_the_models_an_extra_is_missing_for(monkeypatch):
    """Without SymPy (the 'symbolic' extra) the derived models cannot be built: `tvadapt compile` says which it
    skipped and why, in one line, and compiles the others (a user with only the 'fast' extra)."""
    import tvadapt.simulation._warm as warm
    from tvadapt._errors import ScenarioError
    real = warm.scenario

    def scenario(name):
        if "filling" in name:
            raise ScenarioError("filling-arm: plant.model: tvadapt.models.symbolic needs SymPy: pip install 'tvadapt[symbolic]'")
        return real(name)
    monkeypatch.setattr(warm, "scenario", scenario)
    log = io.StringIO()
    names = warm.compile_models(log)
    assert names and not any("filling" in n for n in names) and "single-link" in names
    lines = log.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tvadapt compile: skipped the models of filling-arm")
    assert "pip install 'tvadapt[symbolic]'" in lines[0]
