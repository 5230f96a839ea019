"""tvadapt sweep: expansion, stable ids, the durable table, resume, refusal, workers, errors."""

import io
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tvadapt
from tvadapt._cli import main
from tvadapt._errors import ScenarioError
from tvadapt.experiments.sweep import SweepSpec, parse_grid, parse_random
from tvadapt.experiments.sweep._driver import read_table
from tvadapt.experiments.sweep._execute import flatten
from tvadapt.experiments.sweep._spec import expand, latin_hypercube, make_axis, run_id
from tvadapt.experiments.sweep._table import RunTable, parse
from tvadapt.scenarios._io import with_settings
from tvadapt.scenarios._schema import to_dict

SHORT = {"loop.duration": 0.2, "loop.settle_time": 0.1}  # 100 samples: a run costs ~0.1 s in the Python loop
GRID = {"control.gains.Kv": [[600.0], [1160.0]], "control.gains.Lambda": [20.0, 50.0]}


def quiet():
    return io.StringIO()


def small_sweep(out, **kw):
    args = dict(grid=GRID, settings=SHORT, out=out, workers=2, figures=False, log=quiet())
    args.update(kw)
    return tvadapt.sweep("paper-two-link", **args)


def lines(path):
    """The table's rows as text, in a fixed order (completion order differs between runs)."""
    text = path.read_text()
    head, *rows = text.splitlines()
    return head, sorted(rows)


# ---------------------------------------------------------------------------------------
# syntax and expansion
# ---------------------------------------------------------------------------------------

def test_grid_syntax():
    assert parse_grid("control.gains.Kv=[500.0],[800.0]") == ("control.gains.Kv", [[500.0], [800.0]])
    assert parse_grid("control.gains.Kv=[500.0, 1.0]") == ("control.gains.Kv", [[500.0, 1.0]])
    assert parse_grid("loop.velocity=measured,difference") == ("loop.velocity", ["measured", "difference"])
    assert parse_grid("loop.delay = 0, 1 ,2") == ("loop.delay", [0, 1, 2])
    assert parse_grid('name="a,b",c') == ("name", ["a,b", "c"])
    assert parse_random("control.gains.eps=0.05:0.2") == ("control.gains.eps", make_axis("k", 0.05, 0.2))
    key, a = parse_random("control.gains.gamma.I=[1.0]:[2.0]".replace("[", "").replace("]", "") + ":log")
    assert a.log and (a.lo, a.hi) == (1.0, 2.0)
    assert parse_random("loop.delay=0:3")[1].integer
    for bad in ("loop.delay", "=1,2", "loop.delay=1,,2"):
        with pytest.raises(ScenarioError):
            parse_grid(bad)
    for bad in ("k=1", "k=2:1", "k=a:b", "k=0:1:cube", "k=0:1:log"):
        with pytest.raises(ScenarioError):
            parse_random(bad)


def test_grid_is_the_product_in_definition_order_with_stable_ids():
    base = to_dict(with_settings(tvadapt.scenario("paper-two-link"), SHORT))
    spec = SweepSpec(base=base, grid=dict(GRID), controllers=("taylor-adaptive", "robust"))
    runs = expand(spec)
    assert len(runs) == 2 * 2 * 2
    assert [(r.params["control.gains.Kv"][0], r.params["control.gains.Lambda"], r.controller) for r in runs] == [
        (kv, lam, c) for kv in (600.0, 1160.0) for lam in (20.0, 50.0) for c in ("taylor-adaptive", "robust")]
    assert len({r.run_id for r in runs}) == len(runs)
    # the id is the scenario after the settings: spelling and axis order do not matter ...
    respelled = SweepSpec(base=base, grid={"control.gains.Lambda": [20, 50], "control.gains.Kv": [600, 1160]},
                          controllers=("robust", "taylor-adaptive"))
    assert {r.run_id for r in expand(respelled)} == {r.run_id for r in runs}
    # ... and it is the hash of exactly that scenario and controller
    sc = with_settings(tvadapt.scenario("paper-two-link"), {**SHORT, "control.gains.Kv": [600.0], "control.gains.Lambda": [50.0]})
    assert run_id(to_dict(sc), "robust") in {r.run_id for r in runs}
    # a duplicate point (1 and 1.0 for a float key) is one run
    dup = SweepSpec(base=base, grid={"control.gains.Lambda": [50, 50.0]})
    assert len(expand(dup)) == 1


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 60), d=st.integers(1, 4), seed=st.integers(0, 2**32 - 1))
def test_latin_hypercube_puts_one_sample_in_each_stratum(n, d, seed):
    u = latin_hypercube(n, d, seed)
    assert u.shape == (n, d) and np.all((u >= 0) & (u < 1))
    for j in range(d):
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    assert np.array_equal(u, latin_hypercube(n, d, seed))


def test_random_axes_are_seeded_and_in_range():
    base = to_dict(with_settings(tvadapt.scenario("paper-two-link"), SHORT))

    def points(seed):
        spec = SweepSpec(base=base, random={"control.gains.eps": make_axis("e", 0.05, 0.2),
                                            "control.gains.q_exponent": make_axis("q", 2.0, 16.0, log=True),
                                            "loop.delay": make_axis("d", 0, 2)}, samples=12, seed=seed)
        return [r.params for r in expand(spec)]

    p = points(3)
    assert len(p) == 12 and p == points(3) and p != points(4)
    eps = np.array([x["control.gains.eps"] for x in p])
    qe = np.array([x["control.gains.q_exponent"] for x in p])
    assert np.all((eps >= 0.05) & (eps <= 0.2)) and np.all((qe >= 2.0) & (qe <= 16.0))
    # log-uniform: one sample in each of the 12 equal strata of log(q_exponent)
    assert sorted(np.floor(12 * np.log(qe / 2.0) / np.log(8.0)).astype(int)) == list(range(12))
    assert {x["loop.delay"] for x in p} <= {0, 1, 2} and all(isinstance(x["loop.delay"], int) for x in p)


# ---------------------------------------------------------------------------------------
# the table
# ---------------------------------------------------------------------------------------

COLS = [("run_id", "str"), ("controller", "str"), ("k", "param"), ("status", "str"), ("x", "float"), ("n", "int"),
        ("ok", "bool"), ("message", "str")]


def test_table_round_trips_bitwise_and_drops_only_a_torn_last_line(tmp_path):
    path = tmp_path / "runs.csv"
    t = RunTable(path, COLS)
    rng = np.random.default_rng(1)
    rows = [{"run_id": f"r{i}", "controller": "pd-ff", "k": [float(v)] if i % 2 else "a,\"b\"", "status": "ok",
             "x": float(v), "n": i, "ok": bool(i % 3), "message": "two\nlines, quoted \"x\""} for i, v in enumerate(rng.normal(size=5) * 1e-7)]
    rows[2]["x"] = None
    for r in rows:
        t.append(r)
    t.close()
    back = RunTable(path, COLS).rows
    assert [r["x"] for r in back] == [r["x"] for r in rows]  # bitwise (repr round trip), None stays None
    assert back[1]["k"] == rows[1]["k"] and back[0]["k"] == 'a,"b"' and back[0]["message"] == 'two lines, quoted "x"'
    whole = path.read_bytes()
    # a crash in the middle of the last write: the torn line is dropped, the rest kept
    for cut in (1, 10, len(whole.splitlines(keepends=True)[-1]) - 1):
        path.write_bytes(whole[:-cut])
        t = RunTable(path, COLS)
        assert [r["run_id"] for r in t.rows] == ["r0", "r1", "r2", "r3"] and t.dropped > 0
        assert path.read_bytes() == whole[:whole.rstrip(b"\n").rfind(b"\n") + 1]
    # a damaged line before the last one is an error, not numbers
    path.write_bytes(whole.replace(b"pd-ff", b"pd-fX", 1))
    with pytest.raises(ScenarioError, match="line 2 is damaged"):
        RunTable(path, COLS)
    with pytest.raises(ScenarioError, match="columns differ"):
        parse(whole, COLS[:-1], "t")


# ---------------------------------------------------------------------------------------
# sweeps end to end
# ---------------------------------------------------------------------------------------

def test_table_holds_the_runs_metrics_and_is_identical_for_1_and_2_workers(tmp_path):
    f1 = small_sweep(tmp_path / "w1", workers=1, controllers=["taylor-adaptive", "robust"])
    f2 = small_sweep(tmp_path / "w2", workers=2, controllers=["taylor-adaptive", "robust"])
    assert len(f1) == 8 and (f1["status"] == "ok").all()
    assert f2.equals(f1)
    assert lines(tmp_path / "w1" / "runs.csv") == lines(tmp_path / "w2" / "runs.csv")  # bitwise, as text
    # one row against a run made here, directly (the table is the run's metrics, flattened)
    row = f1.iloc[5]
    sc = with_settings(tvadapt.scenario("paper-two-link"), {**SHORT, "control.gains.Kv": row["control.gains.Kv"],
                                                            "control.gains.Lambda": row["control.gains.Lambda"]})
    res = tvadapt.simulate(sc, row["controller"], progress=False)
    want = flatten(res.metrics(), [0], 2)
    for k, v in want.items():
        assert row[k] == v, k
    assert row["run_id"] == run_id(to_dict(sc), row["controller"])


def test_resume_runs_only_what_is_missing(tmp_path):
    out = tmp_path / "s"
    first = small_sweep(out)
    table = out / "runs.csv"
    head, rows = lines(table)
    # as after a crash: two rows never written and a torn third
    text = table.read_text().splitlines(keepends=True)
    table.write_text("".join(text[:3]) + text[3][:17])
    log = quiet()
    again = small_sweep(out, log=log)
    assert "4 runs, 2 already done, 2 to run" in log.getvalue() and "dropped a partial last line" in log.getvalue()
    assert lines(table) == (head, rows)
    assert again.equals(first)
    log = quiet()
    small_sweep(out, log=log)
    assert "4 already done, 0 to run" in log.getvalue()
    assert lines(table) == (head, rows)


def test_a_changed_definition_is_refused(tmp_path, capsys):
    out = tmp_path / "s"
    small_sweep(out, grid={"control.gains.Lambda": [50.0]})
    before = (out / "runs.csv").read_bytes()
    with pytest.raises(ScenarioError, match=r"holds a different sweep \(differs in: grid\)"):
        small_sweep(out, grid={"control.gains.Lambda": [40.0, 50.0]})
    with pytest.raises(ScenarioError, match=r"differs in: the base scenario \(its file or --set\)"):
        small_sweep(out, grid={"control.gains.Lambda": [50.0]}, settings={**SHORT, "loop.duration": 0.3})
    argv = ["sweep", "paper-two-link", "--set", "loop.duration=0.2", "--set", "loop.settle_time=0.1",
            "--grid", "control.gains.Lambda=50.0", "--controller", "robust", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "differs in: controllers" in err
    assert (out / "runs.csv").read_bytes() == before


@pytest.mark.parametrize("args, names", [
    (["--grid", "loop.durashun=1,2"], "loop.durashun"),
    (["--grid", "loop.duration=0.2,-1"], "loop.duration=-1"),
    (["--grid", "control.gains.Kv=[1.0, 2.0]"], "control.gains.Kv"),
    (["--random", "control.gains.eps=0.1:0.2"], "--samples"),
    (["--random", "control.gains.eps=0.2:0.1", "--samples", "2"], "control.gains.eps"),
    (["--grid", "loop.delay=x"], "loop.delay"),
    (["--grid", "loop.Ts=0.002", "--controller", "nope"], "nope"),
    (["--grid", "controller=robust,pd-ff"], "--controller NAME1,NAME2"),
])
def test_bad_keys_and_values_are_one_line_errors_exit_2(tmp_path, capsys, args, names):
    argv = ["sweep", "paper-two-link", "--set", "loop.duration=0.2", "--out", str(tmp_path / "s"), *args]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tvadapt: error:") and err.count("\n") == 0 and names in err, err
    assert not (tmp_path / "s" / "runs.csv").exists()


def test_cli_sweep_writes_table_manifest_summary_and_figures(tmp_path, capsys):
    out = tmp_path / "s"
    argv = ["sweep", "paper-two-link", "--set", "loop.duration=0.2", "--set", "loop.settle_time=0.1",
            "--grid", "control.gains.Kv=[600.0],[1160.0]", "--random", "control.gains.eps=0.05:0.2", "--samples", "2",
            "--controller", "taylor-adaptive,robust", "--workers", "2", "--out", str(out)]
    assert main(argv) == 0
    man = json.loads((out / "sweep.json").read_text())
    assert man["runs"] == 8 and man["definition"]["random"]["control.gains.eps"]["lo"] == 0.05
    frame = read_table(out)
    assert len(frame) == 8 and set(frame["controller"]) == {"taylor-adaptive", "robust"}
    summary = (out / "summary.md").read_text()
    col = frame["peak_error_settled_joint1"]
    best = frame[col == col.min()]  # eps does not act in 0.2 s: runs that differ only in it tie exactly, and which
    # of them the table lists first depends on which worker finished first
    assert any(f"| peak_error_settled_joint1 | {col.min():.4g} | {rid} |" in summary for rid in best["run_id"]), summary
    figs = sorted(p.name for p in (out / "figures").iterdir())
    assert figs == ["heatmap_control.gains.Kv__control.gains.eps.png", "vs_control.gains.Kv.png", "vs_control.gains.eps.png"]


def test_an_invalid_combination_is_recorded_not_fatal(tmp_path):
    # each value is valid with the base scenario's others; Ts = 0.001 with substep = 0.0004 is not a
    # whole number of substeps
    frame = tvadapt.sweep("paper-single-link", grid={"loop.substep": [0.0005, 0.0004], "loop.Ts": [0.001, 0.002]},
                          settings=SHORT, out=tmp_path / "s", workers=1, figures=False, log=quiet())
    bad = frame[frame["status"] == "invalid"]
    assert len(bad) == 1 and "loop.substep" in bad.iloc[0]["message"]
    assert (frame["status"] == "ok").sum() == 3


_text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=20)


@settings(max_examples=50, deadline=None)
@given(rows=st.lists(st.tuples(st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.none()),
                               st.one_of(_text, st.lists(st.floats(allow_nan=False, allow_infinity=False), max_size=3)),
                               _text), min_size=1, max_size=6),
       data=st.data())
def test_any_cut_of_the_table_reads_back_as_its_whole_rows(tmp_path_factory, rows, data):
    """Property: a table truncated at any byte (a crash mid-write) opens as exactly its complete lines."""
    path = tmp_path_factory.mktemp("t") / "runs.csv"
    t = RunTable(path, COLS)
    want = []
    for i, (x, k, msg) in enumerate(rows):
        t.append({"run_id": f"r{i}", "controller": "c", "k": k, "status": "ok", "x": x, "n": i, "ok": True, "message": msg})
        want.append((x, k, " ".join(msg.split())))
    t.close()
    whole = path.read_bytes()
    back = RunTable(path, COLS).rows
    assert [(r["x"], r["k"], r["message"]) for r in back] == want  # floats bitwise, any text
    head = len(whole.splitlines(keepends=True)[0])
    cut = data.draw(st.integers(head, len(whole)))
    path.write_bytes(whole[:cut])
    complete = whole[:cut].count(b"\n") - 1
    assert [r["run_id"] for r in RunTable(path, COLS).rows] == [f"r{i}" for i in range(complete)]
