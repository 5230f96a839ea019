"""The expression language: refuses anything that could reach Python, differentiates and bounds exactly."""

import builtins
import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tvadapt
from tvadapt._errors import ScenarioError
from tvadapt.scenarios import _expr as E
from tvadapt.scenarios import builtin_text, loads
from tvadapt.scenarios._io import with_settings
from tvadapt.scenarios._signals import SineBank

HOSTILE = [
    ("__import__('os').system('touch {f}')", "only calls of sin, cos, exp, tanh, sqrt, log by name"),
    ("open('{f}', 'w').write('x')", "only calls of"),
    ("open('{f}', 'w')", "function 'open' is not allowed"),
    ("sentinel()", "function 'sentinel' is not allowed"),
    ("t.__class__", "attribute access not allowed"),
    ("().__class__.__bases__[0].__subclasses__()", "only calls of"),
    ("sin.__globals__", "attribute access not allowed"),
    ("[t][0]", "subscripts not allowed"),
    ("(lambda: sentinel())()", "only calls of"),
    ("[sentinel() for x in (1,)]", "comprehensions not allowed"),
    ("sum(sentinel() for x in (1,))", "function 'sum' is not allowed"),
    ("exec('sentinel()')", "function 'exec' is not allowed"),
    ("eval('1')", "function 'eval' is not allowed"),
    ("9**9**9", "exponent 9 too large"),
    ("t**t", "exponent of \\*\\* must be a constant"),
    ("2**100", "exponent 100 too large"),
    ("1e308*1e308", "overflows"),
    ("x + 1", "unknown name 'x'"),
    ("sin(t, t)", "takes exactly one argument"),
    ("sin(x=t)", "takes exactly one argument"),
    ("abs(t)", "function 'abs' is not allowed"),
    ("t if t else 1", "if-else not allowed"),
    ("t > 1", "comparisons not allowed"),
    ("'text'", "constant 'text' is not allowed"),
    ("True", "constant True is not allowed"),
    ("1j", "constant 1j is not allowed"),
    ("(y := 3)", ":= not allowed"),
    ("f'{t}'", "strings not allowed"),
    ("(" * 60 + "t" + ")" * 60, "nested too deeply"),
    ("-" * 200 + "t", "nested too deeply|too large"),
    ("+".join(["t"] * 300), "nested too deeply|too large"),
    ("t" + " " * 1001, "too long"),
    ("sin(t", "not a valid expression"),
    ("1/0", "division by zero"),
    ("sqrt(-1)", "not defined"),
    ("", "empty expression"),
    ("t\x00", "not a valid expression"),
]


@pytest.mark.parametrize("text, match", HOSTILE)
def test_hostile_input_is_refused_and_nothing_runs(text, match, tmp_path, monkeypatch):
    """Refused with a one-line error; the sentinel is never called and no file appears."""
    calls = []
    monkeypatch.setattr(builtins, "sentinel", lambda *a: calls.append(a), raising=False)

    def forbidden(*a, **k):
        raise AssertionError("eval/exec must never be called")

    monkeypatch.setattr(builtins, "eval", forbidden)
    monkeypatch.setattr(builtins, "exec", forbidden)
    marker = tmp_path / "pwned"
    text = text.replace("{f}", str(marker))
    t = time.monotonic()
    with pytest.raises(ScenarioError, match=match) as exc:
        E.parse(text, "plant.parameters.I")
    assert time.monotonic() - t < 1.0  # refused before any work (9**9**9 is never computed)
    assert "\n" not in str(exc.value) and str(exc.value).startswith("plant.parameters.I: ")
    assert not calls and not marker.exists()


def test_hostile_expression_in_a_file_names_the_file_and_key(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(builtins, "sentinel", lambda *a: calls.append(a), raising=False)
    marker = tmp_path / "pwned"
    text = builtin_text("paper-single-link").replace(
        "[plant.parameters.I]        # kg m^2: 3 + 1.5 sin(2 pi 2 t)\noffset = 3.0\namplitude = [1.5]\nfrequency = [2.0]",
        f"[plant.parameters]\nI = \"__import__('os').system('touch {marker}') + sentinel()\"")
    assert "__import__" in text
    with pytest.raises(ScenarioError, match=r"^my\.toml: plant\.parameters\.I: only calls of"):
        loads(text, "my.toml")
    assert not calls and not marker.exists()


def test_source_never_evaluates_text():
    """A guard on the whole package: no eval/exec/compile of text, no pickle, no SymPy string parsing."""
    import pathlib
    import re
    src = pathlib.Path(tvadapt.__file__).parent
    bad = re.compile(r"(?<![\w.])(eval|exec|compile)\(|import pickle|pickle\.loads?\(|cPickle|import dill|joblib\.load|"
                     r"allow_pickle\s*=\s*True|import marshal|import shelve|yaml\.load")
    # SymPy's string parsers: tvadapt.models.symbolic takes SymPy objects from Python callers (its sympify
    # calls convert those), never text from a file; everywhere else they must not appear at all
    strings = re.compile(r"sympify|parse_expr")
    # the compiled engine execs the entry-point source it generates itself (from its own kernel's
    # signatures, into its cache), never text from a scenario: that one line is allowed
    # and the kernel execs kernel.design_view's source, generated from the constant field table engine.pack.DESIGN_FIELDS,
    # and the views and sizes of the step's buffers, generated from the constant tables of engine.layout
    # and the law's C function and the projection's rare paths' two forms, generated from tvadapt's own functions
    # (engine._build._define: law_flat's source with its arguments rebuilt from pointers, _apart_sources)
    generated = {'exec(compile(path.read_text(), str(path), "exec"), ns)',
                 'exec(compile(source, str(path), "exec"), ns)  # generated from tvadapt\'s own functions (not text from a file)',
                 'exec(compile(source, f"<tvadapt.engine: {name}>", "exec"), globals())',
                 'exec(compile(source, f"<tvadapt.engine._layout: {name}>", "exec"), ns)  # the table\'s own expressions, not text from a file'}
    hits = [f"{p}:{i}" for p in src.rglob("*.py") for i, line in enumerate(p.read_text().splitlines(), 1)
            if (bad.search(line) and not (p.parent.name == "engine" and line.strip() in generated))
            or (strings.search(line) and "symbolic" not in p.parts)]
    assert not hits, hits


# ---------------------------------------------------------------------------------------
# derivatives and bounds against independent references
# ---------------------------------------------------------------------------------------

sines = st.lists(st.tuples(st.floats(-5, 5, allow_nan=False), st.floats(0.1, 3.0), st.floats(-3, 3)), min_size=1, max_size=3)


def sine_text(offset, terms):
    return f"{offset!r}" + "".join(f" + ({a!r})*sin(2*pi*{f!r}*t + ({ph!r}))" for a, f, ph in terms)


@settings(max_examples=25, deadline=None)
@given(offset=st.floats(-10, 10), terms=sines, order=st.integers(0, 4))
def test_sum_of_sines_matches_closed_form(offset, terms, order):
    """Derivatives equal the sines' closed form; the bound is >= every sample and within tolerance of it."""
    ex = E.Expression(sine_text(offset, terms))
    ref = tvadapt.equations._taylor.Sines(offset, tuple(a for a, _, _ in terms), tuple(f for _, f, _ in terms), tuple(p for _, _, p in terms))
    H = 4.0
    ts = np.linspace(0.0, H, 20001)
    scale = sum(abs(a) * (2 * math.pi * f) ** order for a, f, _ in terms) + abs(offset) + 1.0
    np.testing.assert_allclose(ex.values(ts, order), ref.derivative(ts, order), rtol=0, atol=1e-11 * scale)
    b = ex.derivative_bound(order, H)
    dense = np.abs(ref.derivative(ts, order)).max()
    # the sampled max misses the true sup by at most h/2 * sup|f^(order+1)| (mean value theorem)
    slack = 0.5 * (ts[1] - ts[0]) * ref.derivative_bound(order + 1)
    assert dense * (1 - 1e-12) <= b <= (1 + 2 * E.RTOL) * (dense + slack) + 1e-11
    assert b <= ref.derivative_bound(order) * (1 + 1e-9) + 1e-12  # never above the triangle-inequality bound


def test_single_sine_bound_is_the_closed_form():
    ex = E.Expression("3 + 1.5*sin(4*pi*t)")
    for p in range(6):
        exact = 1.5 * (4 * math.pi) ** p + (3.0 if p == 0 else 0.0)
        assert ex.derivative_bound(p, 10.0) == pytest.approx(exact, rel=1e-9)


MIXED = "exp(-t/3)*sin(3*t) + sqrt(2 + cos(t))/(1.5 + tanh(t - 2)) + log(2 + t)**2 - (1 + t)**(-1.5) + t**3/50"


def to_sympy(node, sp, t):
    k = node[0]
    if k == "c":
        return sp.Float(node[1], 30)
    if k == "t":
        return t
    if k in "+-*/":
        a, b = to_sympy(node[1], sp, t), to_sympy(node[2], sp, t)
        return {"+": a + b, "-": a - b, "*": a * b, "/": a / b}[k]
    if k == "neg":
        return -to_sympy(node[1], sp, t)
    if k == "pow":
        return to_sympy(node[1], sp, t) ** sp.Float(node[2], 30)
    return getattr(sp, k)(to_sympy(node[1], sp, t))


def test_derivatives_match_sympy():
    """Our tree differentiation against SymPy's (the tree converted node by node, no string parsing)."""
    sp = pytest.importorskip("sympy")
    t = sp.Symbol("t")
    ex = E.Expression(MIXED)
    f = to_sympy(ex.tree, sp, t)
    ts = np.linspace(0.0, 6.0, 41)
    for p in range(4):
        ref = sp.lambdify(t, sp.diff(f, t, p), "numpy")(ts) * np.ones_like(ts)
        np.testing.assert_allclose(ex.values(ts, p), ref, rtol=1e-10, atol=1e-12)


def test_bound_of_a_mixed_expression_encloses_dense_sampling():
    ex = E.Expression(MIXED)
    H = 6.0
    ts = np.linspace(0.0, H, 600001)
    for p in range(3):
        b = ex.derivative_bound(p, H)
        dense = np.abs(ex.values(ts, p)).max()
        slack = (ts[1] - ts[0]) * np.abs(ex.values(ts, p + 1)).max()  # sampling can miss at most this
        assert dense <= b <= (1 + 2 * E.RTOL) * (dense + slack), (p, b, dense)


def test_numba_compiles_the_postfix_evaluator():
    numba = pytest.importorskip("numba")
    _, run_many = E.jit_evaluators(numba.njit)
    ex = E.Expression(MIXED)
    ts = np.linspace(0.0, 6.0, 1001)
    for p in range(3):
        ops, args, depth = ex.program(p)
        got = run_many(ops, args, ts, np.empty(ts.shape[0]), np.empty(depth))
        np.testing.assert_allclose(got, ex.values(ts, p), rtol=1e-12, atol=1e-12)
        plain = E.run_program_many(ops, args, ts, np.empty(ts.shape[0]), np.empty(depth))
        np.testing.assert_allclose(plain, ex.values(ts, p), rtol=1e-13, atol=1e-13)


def test_text_round_trip():
    ex = E.Expression(MIXED)
    assert E.parse(E.to_text(ex.tree)) == ex.tree


@pytest.mark.parametrize("text, match", [
    ("sqrt(t - 1)", r"argument of sqrt must be > 0 over the run; it is not at t = 0"),
    ("1/(t - 5)", r"a denominator must be != 0 over the run"),
    ("log(cos(t))", r"argument of log must be > 0"),
    ("(t - 2)**0.5", r"base of \*\* 0.5 must be > 0"),
    ("exp(exp(t))", r"not bounded over the run"),
])
def test_domain_is_proved_over_the_run(text, match):
    with pytest.raises(ScenarioError, match=match):
        E.Expression(text, "control.desired[0]").check_domain(10.0)
        E.Expression(text, "control.desired[0]").derivative_bound(0, 10.0)


def test_domain_accepts_what_is_defined():
    E.Expression("sqrt(1.001 - cos(t))").check_domain(10.0)  # min 0.001 at t = 0, 2 pi
    E.Expression("log(2 + sin(t)) / (1.5 + cos(3*t))").check_domain(10.0)


# ---------------------------------------------------------------------------------------
# in scenarios
# ---------------------------------------------------------------------------------------

def test_expression_scenario_equals_the_sines_scenario():
    sc = with_settings(tvadapt.scenario("paper-single-link"), {"loop.duration": 0.5})
    sx = with_settings(sc, {"plant.parameters.I": "3 + 1.5*sin(4*pi*t)", "plant.disturbance": ["120*sin(3*pi*t)"],
                            "control.desired": ["0.5*sin(pi*t)"]})
    assert loads(tvadapt.scenarios.dumps(sx)) == sx
    from tvadapt.controllers._build import build_design
    for c in ("taylor-adaptive", "robust"):
        a, b = build_design(sc, c), build_design(sx, c)
        for k in ("c_phi", "c_d", "dphi", "ddphi", "dd"):
            np.testing.assert_allclose(getattr(b, k), getattr(a, k), rtol=1e-9)
    r1, r2 = tvadapt.simulate(sc), tvadapt.simulate(sx)
    # sin(4 pi t) and sin(2 pi 2 t) differ by rounding only; the loop amplifies that little in 0.5 s
    np.testing.assert_allclose(r2.q, r1.q, rtol=0, atol=1e-12)
    bank = SineBank(sx.plant_spec.parameters.values(), horizon=0.5)
    ts = np.linspace(0, 0.5, 11)
    np.testing.assert_allclose(bank.values(ts, 1)[:, 0], [bank.derivative(x, 1)[0] for x in ts], rtol=1e-14)


def test_expression_mixed_with_sines_and_a_table_form():
    sc = with_settings(tvadapt.scenario("paper-single-link"),
                       {"plant.parameters.I": {"offset": 3.0, "amplitude": [1.0], "frequency": [2.0], "expression": "0.5*sin(4*pi*t)"}})
    np.testing.assert_allclose(sc.plant.parameters(0.1), [3.0 + 1.5 * math.sin(4 * math.pi * 0.1)], rtol=1e-14)


def test_bad_expression_in_scenario_names_the_key():
    with pytest.raises(ScenarioError, match=r"^--set: control.desired\[0\]: the argument of sqrt must be > 0"):
        with_settings(tvadapt.scenario("paper-single-link"), ["control.desired=['sqrt(t - 20)']"])
    with pytest.raises(ScenarioError, match=r"^scenario: plant.parameters.I: .*mass matrix is not positive definite|"
                                            r"^scenario: plant.parameters: the mass matrix is not positive definite"):
        with_settings(tvadapt.scenario("paper-single-link"), {"plant.parameters.I": "1 - 2*sin(t)"})
