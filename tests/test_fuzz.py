"""Fuzzing the boundary: generated scenario files and command lines, valid and invalid.

Whatever comes in: a ScenarioError of one line or a result, never another exception (a
traceback), never a hang (each example runs under an alarm), never a non-finite result reported
as a success. The budget is fixed (max_examples, no shrinking deadline) so CI stays fast.
And the hand-written corpus tests/data/bad/*.toml: each file gives exactly the message written
on its first line.
"""

import contextlib
import io
import json
import math
import os
import signal
import warnings
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tvadapt
from tvadapt._cli import main
from tvadapt._errors import ScenarioError
from tvadapt.scenarios import builtin_text, loads
from tvadapt.scenarios._io import with_settings

BAD = Path(__file__).parent / "data" / "bad"
FUZZ = settings(max_examples=80, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
ALARM_S = 300  # an example that takes longer has hung: the first run of a model pair compiles the loop
# (about 75 s of CPU on the 2-core machine, more under load), which 30 s did not allow under a parallel run


@contextlib.contextmanager
def alarm(seconds=ALARM_S):
    def boom(*a):
        raise TimeoutError(f"hung for more than {seconds} s")
    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize("path", sorted(BAD.glob("*.toml")), ids=lambda p: p.stem)
def test_bad_file_gives_its_exact_message(path, monkeypatch, capsys):
    expected = path.read_bytes().split(b"\n", 1)[0].decode("ascii").removeprefix("# expect: ")
    monkeypatch.chdir(BAD)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main(["run", path.name])
    err = capsys.readouterr().err
    assert code == 2
    assert err == f"tvadapt: error: {expected}\n"


def test_corpus_is_big_enough():
    assert len(list(BAD.glob("*.toml"))) >= 25


# ---------------------------------------------------------------------------------------
# generated scenario files
# ---------------------------------------------------------------------------------------

BASE = {name: __import__("tomllib").loads(builtin_text(name)) for name in ("paper-single-link", "paper-two-link")}


def get(d, path):
    for p in path:
        if not isinstance(d, dict):
            return None
        d = d.get(p)
    return d


def leaves(d, prefix=()):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from leaves(v, prefix + (k,))
        yield prefix + (k,)


# every [loop] key of the schema (fault keys too, which the built-in files leave out)
LOOP_KEYS = [("loop", f.name) for f in __import__("dataclasses").fields(tvadapt.scenarios._schema.Loop)]
LEAVES = {name: sorted(set(leaves(d)) | set(LOOP_KEYS)) for name, d in BASE.items()}


def _numeric(v):
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) or (isinstance(v, list) and v and all(_numeric(x) for x in v))


NUMERIC = {name: [p for p in LEAVES[name] if _numeric(get(BASE[name], p))] for name in BASE}

values = st.recursive(
    st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
              st.sampled_from(["", "t", "3 + sin(t)", "sqrt(t)", "1/t", "exp(t)**8", "__import__('os')", "sin(", "hold",
                               "difference", "continuous", "robust", "x" * 50, "9**9**9", "log(2 + cos(40*t))"]),
              st.floats(-1e3, 1e3), st.integers(0, 8), st.sampled_from([1e-4, 0.01, 0.5, 1.0, 1e-300]),
              st.lists(st.sampled_from([0.5, 10.0, 200.0, 1e300]), min_size=1, max_size=2)),
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(st.sampled_from(["centre", "half_width", "offset", "amplitude",
                                                                                            "frequency", "I", "zz"]), inner, max_size=3)),
    max_leaves=6)


def _scale(x, factor):
    return type(x)(x * factor) if isinstance(x, (int, float)) and not isinstance(x, bool) else x


@st.composite
def scenario_files(draw):
    """A built-in scenario with 1-3 edits: mostly plausible (numbers scaled: often still valid, so it
    runs), else wild (any value, sometimes under a misspelt key)."""
    name = draw(st.sampled_from(sorted(BASE)))
    data = json.loads(json.dumps(BASE[name]))
    for _ in range(draw(st.integers(1, 3))):
        plausible = draw(st.integers(0, 3)) > 0
        path = draw(st.sampled_from(NUMERIC[name] if plausible else LEAVES[name]))
        old = get(data, path)
        if plausible and _numeric(old):
            factor = draw(st.sampled_from([0.0, -1.0, 0.5, 0.9, 1.1, 2.0, 10.0, 1e3]))
            new = [_scale(x, factor) for x in old] if isinstance(old, list) else _scale(old, factor)
        else:
            if draw(st.integers(0, 3)) == 0:
                path = path[:-1] + (draw(st.sampled_from(["typo", path[-1] + "s", path[-1][:-1] or "x"])),)
            new = draw(values)
        node = data
        for p in path[:-1]:
            if not isinstance(node.get(p), dict):
                node[p] = {}
            node = node[p]
        node[path[-1]] = new
    try:
        return tomli_w.dumps(data)
    except (TypeError, ValueError):  # not representable in TOML (e.g. a mixed-type array): a raw edit instead
        raw = draw(st.sampled_from(["-1", "inf", '"x"', "[1]", "1e400"]))
        return builtin_text(name).replace("duration = 10.0", "duration = " + raw)


def check_result(sc):
    """Run a shortened copy; a finite record unless the status says otherwise, JSON-clean metrics."""
    from tvadapt.controllers._build import control_period
    Tc = control_period(sc)
    short = with_settings(sc, {"loop.duration": 25 * Tc, "loop.settle_time": 0.0})
    r = tvadapt.simulate(short, progress=False)
    m = r.metrics()
    json.dumps(m, allow_nan=False)
    if r.status == "ok":
        assert r.complete
        for a in (r.q, r.dq, r.tau, r.theta):
            assert np.all(np.isfinite(a))
        assert all(math.isfinite(x) for x in m["peak_error"])
    else:
        assert r.status == "diverged" and r.message and not r.complete


@FUZZ
@given(text=scenario_files())
def test_generated_scenario_files(text):
    with alarm(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            sc = loads(text, "fuzz.toml")
        except ScenarioError as exc:
            msg = str(exc)
            assert msg.startswith("fuzz.toml: ") and "\n" not in msg and "Traceback" not in msg
            return
        check_result(sc)


# ---------------------------------------------------------------------------------------
# generated command lines
# ---------------------------------------------------------------------------------------

TOKENS = ["run", "list", "scenario", "show", "bounds", "verify", "robustness", "reproduce", "paper-single-link", "paper-two-link",
          "paper-singel-link", "nofile.toml", "--c", "--T", "--p", "--set", "--controller", "--workers", "--only", "--help",
          "robust", "pd-ff", "mpc", "0", "-1", "2", "1e300", "nan", "abc", "loop.delay=1", "loop.delay=-1", "loop.Ts=0",
          "control.gains.eps=2", "x=y", "=", "loop=3", "plant.parameters.I='sqrt(t-1)'", "control.gains.Kv=[1e6]", "--set=loop"]


@FUZZ
@given(argv=st.lists(st.sampled_from(TOKENS), min_size=0, max_size=7))
def test_generated_command_lines(argv, tmp_path_factory):
    argv = list(argv)
    if argv and argv[0] in ("reproduce", "robustness"):
        argv += ["--workers", "0"]  # refused before any work: the fuzz checks parsing, not long runs
    if argv and argv[0] == "run":
        argv += ["--set", "loop.duration=0.004", "--set", "loop.settle_time=0", "--json"]
    out, err = io.StringIO(), io.StringIO()
    with alarm(), warnings.catch_warnings(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        warnings.simplefilter("ignore")
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
            code = exc.code
    e = err.getvalue()
    assert "Traceback" not in e
    assert code in (0, 1, 2), (argv, code, e)
    if code == 2:
        assert e.count("\n") == 1 and "error:" in e, (argv, e)
    if code == 0 and argv and argv[0] == "run":
        m = json.loads(out.getvalue())
        assert m["status"] == "ok"


# ---------------------------------------------------------------------------------------
# generated from the schema: every table, every key, every kind of value (tests/schemafuzz.py)
# ---------------------------------------------------------------------------------------

SCHEMA_BASES = ("paper-single-link", "paper-two-link", "filling-arm")  # filling-arm: plant.physical (a derived model)


def _model_names(name):
    from tvadapt.controllers._build import coefficient_names
    from tvadapt.models import get_model
    sc = tvadapt.scenario(name)
    design = get_model(sc.control.design_model or sc.plant_spec.model)
    plant = get_model(sc.plant_spec.model)
    names = dict(coefficient_names(design, len(sc.control.joints or range(plant.n))))
    names["parameters"] = tuple(plant.parameter_names)
    names["physical"] = tuple(getattr(plant, "physical_names", ()))
    names["mujoco_bodies"] = ("payload",)
    return names


def schema_classes():
    """{(base, path, kind): values}: every key the schema has on each base, with every kind of value."""
    from schemafuzz import KINDS, schema_keys
    out = {}
    for base in SCHEMA_BASES:
        data = __import__("tomllib").loads(builtin_text(base))
        for path, _tp, owner in schema_keys(data, _model_names(base)):
            if base == "filling-arm" and path[:2] != ("plant", "physical"):
                continue  # the rest of the schema is covered on the two fast bases
            for kind, vals in KINDS.items():
                out[(base, path, kind, owner)] = vals
    return out


SCHEMA_COUNTS = {}


def test_schema_fuzz_covers_every_field_of_the_schema():
    """A key added to the schema is fuzzed without anyone writing a case: every Class.field is reached."""
    from tvadapt.scenarios import _schema as schema
    from tvadapt.scenarios._scenario import Scenario
    reached = {owner for (_b, _p, _k, owner) in schema_classes()}
    every = set()
    todo, seen = [Scenario], set()
    while todo:
        cls = todo.pop()
        if cls in seen:
            continue
        seen.add(cls)
        for f in __import__("dataclasses").fields(cls):
            every.add(f"{cls.__name__}.{f.name}")
            tp = schema._type_hints(cls)[f.name]
            todo += [a for a in (tp, *__import__("typing").get_args(tp), *[x for a in __import__("typing").get_args(tp)
                                                                            for x in __import__("typing").get_args(a)])
                     if __import__("dataclasses").is_dataclass(a)]
    # a [controllers.NAME] table is read as a Gains table (GainsOverride.gains, its keys GainsOverride.keys): fuzzed as Gains
    every -= {"GainsOverride.gains", "GainsOverride.keys"}
    assert "Gains.Kv" in every
    missing = every - reached
    assert not missing, f"schema fields the fuzz never reaches: {sorted(missing)}"
    assert len(every) >= 60


@pytest.mark.parametrize("base", SCHEMA_BASES)
def test_schema_fuzz(base, capsys):
    """Each (key, kind of value) class of the base, every value of the kind: a one-line error naming the file
    and the key, or a scenario that validates and runs (ok, or diverged with its message)."""
    import time
    import tomllib

    from schemafuzz import check, label
    data = tomllib.loads(builtin_text(base))
    classes = {k: v for k, v in schema_classes().items() if k[0] == base}
    t0 = time.monotonic()
    bad, cases = [], 0
    for (_b, path, kind, _owner), vals in classes.items():
        for v in vals:
            cases += 1
            why = check(base, data, path, v, allow_diverged=True)
            if why is not None:
                bad.append(f"{label(path)} = {v!r} ({kind}): {why}")
    SCHEMA_COUNTS[base] = (len(classes), cases, len(bad), time.monotonic() - t0)
    with capsys.disabled():
        print(f"\nschema fuzz {base}: {len(classes)} classes, {cases} cases, {len(bad)} failures, "
              f"{time.monotonic() - t0:.1f} s")
    assert not bad, f"{len(bad)} of {cases} cases misbehave:\n" + "\n".join(bad[:40])


# ---------------------------------------------------------------------------------------
# URDF files generated from a real robot's (tests/urdffuzz.py)
# ---------------------------------------------------------------------------------------

URDF_BASES = {"ur5": ("ur_description/urdf/ur5_robot.urdf", {}, "numeric and structural"),
              "panda": ("panda_description/urdf/panda.urdf", {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
                        "structural")}
URDF_COUNTS = {}


def _physical_chain(path, locked) -> str | None:
    """None when every body of the chain read from an accepted file is physical (cheap: no regressor): finite
    parameters, mass >= 0, the inertia about the centre of mass positive semidefinite with the triangle inequality."""
    from tvadapt.models._urdf_chain import read_chain
    from tvadapt.models._urdf_check import inertia_per_kg_problem
    try:
        chain = read_chain(path, locked)
    except ScenarioError:
        return None
    if not (np.all(np.isfinite(chain.Pi)) and np.all(np.isfinite(chain.R)) and np.all(np.isfinite(chain.p))):
        return "accepted, but its chain is not finite"
    for i in range(chain.n):
        m, h, (xx, xy, yy, xz, yz, zz) = chain.Pi[10 * i], chain.Pi[10 * i + 1: 10 * i + 4], chain.Pi[10 * i + 4: 10 * i + 10]
        if m < 0:
            return f"accepted, but body {i + 1} has mass {m:g}"
        if m > 0:
            c = h / m
            Io = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
            problem = inertia_per_kg_problem(c, (Io - m * (c @ c * np.eye(3) - np.outer(c, c))) / m)
            if problem is not None:
                return f"accepted, but body {i + 1} is not a body: {problem}"
    return None


def _finite_model(path, locked, rng) -> str | None:
    """None when the model built from an accepted file is finite with a positive definite mass matrix."""
    from tvadapt.models._urdf_chain import chain_model
    try:
        arm = chain_model(path, locked=locked, samples=16)  # 16 x n rows >= the 10 n columns: the base parameters still found
    except ScenarioError:
        return None  # refused later (a branch, a mimic joint): one line all the same
    phi = arm.parameters_of()
    if not np.all(np.isfinite(phi)):
        return "accepted, but its parameters are not finite"
    for _ in range(3):
        q, dq = rng.uniform(-1, 1, arm.n), rng.uniform(-1, 1, arm.n)
        M = arm.mass_matrix(q, phi)
        if not (np.all(np.isfinite(M)) and np.linalg.eigvalsh(0.5 * (M + M.T)).min() > 0):
            return "accepted, but its mass matrix is not finite and positive definite"
        if not (np.all(np.isfinite(arm.gravity(q, phi))) and np.all(np.isfinite(arm.coriolis_matrix(q, dq, phi)))):
            return "accepted, but its gravity or Coriolis terms are not finite"
    return None


@pytest.mark.parametrize("base", sorted(URDF_BASES))
def test_urdf_fuzz(base, tmp_path, capsys):
    """Each case: a one-line ScenarioError (at most 400 characters) or an accepted file. For every class with an
    accepted case, the chain read from it (on the class's middle element) has physical bodies, and for
    an accepted extreme value (1e-300, 1e300) the model built from it (the middle element) is finite with a positive
    definite mass matrix. No other exception, no hang (the alarm), nothing written but the case's file."""
    import time
    import xml.etree.ElementTree as ET

    from tvadapt.models._urdf_chain import example_robot_path
    from tvadapt.models._urdf_check import checked_root
    from urdffuzz import numeric_cases, structural_cases
    rel, locked, what = URDF_BASES[base]
    try:
        root = ET.parse(example_robot_path(rel)).getroot()
    except ScenarioError as exc:
        pytest.skip(str(exc))
    t0 = time.monotonic()
    gen = structural_cases(root) if what == "structural" else (*numeric_cases(root), *structural_cases(root))
    bad, cases, classes, accepted = [], 0, set(), {}
    with alarm(120):
        for cls, label, data in gen:
            cases += 1
            classes.add(cls)
            try:
                checked_root(f"{base}.urdf", data)
            except ScenarioError as exc:
                msg = str(exc)
                if "\n" in msg or len(msg) > 400 or not msg.startswith("urdf: "):
                    bad.append(f"{label}: not a short one-line error: {msg[:120]!r}")
                continue
            except Exception as exc:  # noqa: BLE001 - the point: no other exception
                bad.append(f"{label}: {type(exc).__name__}: {str(exc)[:120]}")
                continue
            accepted.setdefault(cls, []).append((label, data))
        rng = np.random.default_rng(0)
        path = tmp_path / "case.urdf"
        models = chains = 0
        for cls, items in accepted.items():
            label, data = items[len(items) // 2]  # the class's middle element: its chain's bodies are physical
            chains += 1
            path.write_bytes(data)
            why = _physical_chain(path, locked)
            if why is not None:
                bad.append(f"{label}: {why}")
            if "=" in cls and not any(cls.endswith(v) for v in ("=1e-300", "=1e300")):
                continue  # a plausible value (0, -1 where allowed): its bodies are checked above
            models += 1  # an extreme value accepted: the model built too
            try:
                why = _finite_model(path, locked, rng)
            except Exception as exc:  # noqa: BLE001
                why = f"{type(exc).__name__}: {str(exc)[:120]}"
            if why is not None:
                bad.append(f"{label}: {why}")
    assert sorted(os.listdir(tmp_path)) == ["case.urdf"] or not accepted
    URDF_COUNTS[base] = (cases, len(classes), len(bad))
    with capsys.disabled():
        print(f"\nurdf fuzz {base} ({what}): {len(classes)} classes, {cases} cases, {len(accepted)} classes with an accepted "
              f"case ({chains} chains checked, {models} models built), {len(bad)} failures, "
              f"{time.monotonic() - t0:.1f} s")
    assert not bad, f"{len(bad)} of {cases} cases misbehave:\n" + "\n".join(bad[:40])


# ---------------------------------------------------------------------------------------
# every option of run, design, export (and sweep, tune, report, verify) fed bad values
# ---------------------------------------------------------------------------------------

SHORT_SET = ["--set", "loop.duration=0.02", "--set", "loop.settle_time=0"]
BAD_SETS = ["loop.delay=" + "9" * 5000, "loop.delay=" + "[" * 3000 + "]" * 3000, "loop.delay=" + "[" * 20 + "]" * 20,
            "control.joints=[]", "control.joints=[7]", "control.joints=[0,0]", "x", "=", "loop.duration=1e300",
            "loop.duration=100000", "plant.parameters.I='sqrt(t-1)'", "name=../../x", "control.gains.Kv=[1e300]"]
BAD_OUT_DIRS = ["afile", "/dev/full", "/proc/1/x", "a" * 300, "afile/x", "adir.toml/" + "b" * 256]
BAD_OUT_FILES = ["adir.toml", "/dev/full", "/proc/1/x.toml", "a" * 300 + ".toml", "afile/x.toml", "x.txt"]
BAD_SCENARIOS = ["nofile.toml", "/dev/zero", "deep.toml", "digits.toml", "adir.toml", "afile", "empty-joints.toml", "paper-singel-link"]
BAD_INTS = ["-1", "0", "abc", "1e300", "9" * 5000, ""]
BAD_CONTROLLERS = ["", "nope", "robust,nope", "all", "robust"]

# command: (the valid, cheap base, {option: bad values}); a None option is the positional argument
CLI_OPTIONS = {
    "run": (["run", "paper-single-link", *SHORT_SET],  # no --out unless fuzzed: a valid one would draw a figure
            {None: BAD_SCENARIOS, "--controller": BAD_CONTROLLERS[:4], "--set": BAD_SETS, "--out": BAD_OUT_DIRS, "--json": [None]}),
    "design": (["design", "paper-single-link", *SHORT_SET, "--budget", "0", "--no-margins", "--out", "out/d.toml"],
               {None: BAD_SCENARIOS, "--controller": BAD_CONTROLLERS[:3], "--budget": BAD_INTS + ["10000001"],
                "--workers": BAD_INTS + ["1000"], "--seed": ["-1", "abc", "9" * 5000],
                "--set": [x for x in BAD_SETS if x != "loop.duration=100000"],  # designing a 1e5 s run takes tens of seconds
                "--out": BAD_OUT_FILES, "--tool": ["nope", ""], "--disturbance-order": ["0", "99", "abc", "-1"]}),
    "export": (["export", "paper-single-link", "--out", "out"],
               {None: BAD_SCENARIOS, "--controller": BAD_CONTROLLERS[:3] + ["robust"], "--set": BAD_SETS,
                "--prefix": ["", "A", "a" * 300, "1x", "a-b", "a" * 199], "--out": BAD_OUT_DIRS}),
    "sweep": (["sweep", "paper-single-link", *SHORT_SET, "--grid", "loop.delay=0", "--no-figures", "--out", "out"],
              {None: BAD_SCENARIOS[:4], "--grid": ["loop.delay=", "x=1", "loop.delay=" + "[" * 3000, "loop.delay=" + "9" * 5000],
               "--random": ["loop.delay=0:abc", "a=1:2", "loop.delay=5:1"], "--samples": ["-1", "abc"],
               "--workers": ["0", "-1", "abc"], "--controller": ["nope"], "--set": BAD_SETS[:4], "--out": BAD_OUT_DIRS}),
    "tune": (["tune", "paper-single-link", *SHORT_SET, "--budget", "5", "--population", "5", "--no-figures", "--out", "out"],
             {None: BAD_SCENARIOS[:4], "--controller": ["nope", ""], "--objective": ["nope", "peak_error_settled[9]", ""],
              "--budget": ["-1", "abc", "10000001"], "--population": ["0", "-1", "abc"], "--workers": ["0", "abc"],
              "--fix": ["nope"], "--set": BAD_SETS[:4], "--out": BAD_OUT_DIRS}),
    "report": (["report", "out"], {None: ["nofolder", "afile", "/dev/zero", "adir.toml"], "--out": BAD_OUT_FILES}),
    "verify": (["verify", "afile"], {None: ["nofile.nc", "/dev/zero", "adir.toml", "deep.toml"]}),
}


def _with(base, option, value):
    argv = list(base)
    if option is None:
        argv[1] = value
    elif value is None:
        argv.append(option)  # a flag
    elif option in argv and option != "--set":
        argv[argv.index(option) + 1] = value
    else:
        argv += [option, value]
    return argv


def _files(root: Path) -> set:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _cli_fixtures(folder: Path):
    (folder / "afile").write_text("x")
    (folder / "adir.toml").mkdir()
    (folder / "deep.toml").write_text("a = " + "[" * 3000 + "]" * 3000 + "\n")
    (folder / "digits.toml").write_text("seed = " + "9" * 5000 + "\n")
    (folder / "empty-joints.toml").write_text(builtin_text("paper-single-link").replace("[control]\n", "[control]\njoints = []\n", 1))


@pytest.mark.parametrize("command", sorted(CLI_OPTIONS))
def test_every_cli_option_fed_bad_values(command, tmp_path, monkeypatch, capsys):
    """Each option of the command given each bad value, the other options valid: exit 0 or 1 with no error, or 2 with
    one line `tvadapt: error: ...`; never a traceback; nothing written outside --out (the working folder is compared
    before and after, its out/ aside); each case under the alarm."""
    import time
    monkeypatch.chdir(tmp_path)
    _cli_fixtures(tmp_path)
    base, options = CLI_OPTIONS[command]
    before = _files(tmp_path)
    t0 = time.monotonic()
    bad, cases, ran = [], 0, 0
    if command != "verify":  # the base itself is valid (so that each case changes one thing); verify's is a bad file
        (tmp_path / "out").mkdir()
        (tmp_path / "out" / "summary.md").write_text("# a folder report can render\n")
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()) as err:
            assert main(base) in (0, 1), err.getvalue()[-300:]
    for option, vals in options.items():
        for value in vals:
            cases += 1
            argv = _with(base, option, value)
            shown = " ".join(a if len(a) < 40 else a[:30] + f"...({len(a)})" for a in argv)
            out, err = io.StringIO(), io.StringIO()
            with alarm(120), warnings.catch_warnings(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                warnings.simplefilter("ignore")
                try:
                    code = main(argv)
                except SystemExit as exc:  # argparse: a usage error (2)
                    code = exc.code
                except Exception as exc:  # noqa: BLE001 - the point: no other exception
                    code = f"{type(exc).__name__}: {str(exc)[:120]}"
            e = err.getvalue()
            ran += code in (0, 1)
            errors = [x for x in e.splitlines() if "error:" in x]
            if "Traceback" in e or code not in (0, 1, 2):
                bad.append(f"{shown}: {code!r} {e[-300:]!r}")
            elif code == 2 and (len(errors) != 1 or len(errors[0]) > 1100):
                bad.append(f"{shown}: not one error line: {e[-300:]!r}")
            target = argv[argv.index("--out") + 1] if "--out" in argv else "out"  # a folder, or design's and report's file
            extra = {f for f in _files(tmp_path) - before
                     if f not in ("out", target) and not f.startswith("out/") and not f.startswith(target + "/")}
            if extra:
                bad.append(f"{shown}: wrote outside --out: {sorted(extra)[:3]}")
                before |= extra
    with capsys.disabled():
        print(f"\ncli fuzz {command}: {len(options)} options, {cases} cases ({ran} accepted and run, the rest refused), "
              f"{len(bad)} failures, {time.monotonic() - t0:.1f} s")
    assert not bad, f"{len(bad)} of {cases} cases misbehave:\n" + "\n".join(bad[:30])
