"""A run's memory is estimated before it starts (tvadapt.simulation._memory) and a run that would not fit is refused
with the number, before any table is allocated.

The estimate is checked against what a run really allocates: tracemalloc's peak (NumPy reports its buffers to it) over
simulate() and the result file's dataset, after a warm-up run that pays the one-time costs (imports, compilation,
xarray's first use). It must be an upper bound (a refusal is never needed for a run that fits, and a run that is let
through fits), and within a factor of 8 of the peak (not so loose that a run which fits is refused): measured, it is
1.2 to 3 times the peak on these scenarios (the Result's derived series are counted as a second copy of the log, and the
tables' temporaries at their widest).
"""

import gc
import tracemalloc

import pytest

from tvadapt._cli import main
from tvadapt._errors import ScenarioError
from tvadapt.scenarios import scenario
from tvadapt.scenarios._io import with_settings
from tvadapt.scenarios._validate import MAX_SAMPLES, check_loop
from tvadapt.simulation import _memory
from tvadapt.simulation._loop import design_of, simulate


def _short(name, duration):
    return with_settings(scenario(name), {"loop.duration": duration, "loop.settle_time": 0.0})


@pytest.mark.parametrize("name, duration", [("paper-single-link", 4.0), ("paper-two-link", 4.0), ("filling-arm", 2.0)])
def test_the_estimate_bounds_what_a_run_allocates(name, duration):
    simulate(_short(name, 0.02)).to_xarray()  # the one-time costs
    sc = _short(name, duration)
    gc.collect()
    tracemalloc.start()
    try:
        simulate(sc).to_xarray()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    need = _memory.estimate(sc, sc.plant, design_of(sc, None), check_loop(sc))
    assert peak <= need["peak"] <= 8 * peak, (peak, need)


def test_a_run_that_would_not_fit_is_refused_with_the_number(monkeypatch):
    """The documented longest run (5e7 samples) of paper-single-link: about 72 GiB; refused before any table exists."""
    monkeypatch.setattr(_memory, "available", lambda: 16 * 2**30)
    sc = _short("paper-single-link", MAX_SAMPLES * 0.002)
    calls = []
    import tvadapt.simulation._loop as loop
    monkeypatch.setattr(loop, "loop_arrays", lambda *a, **k: calls.append(a))
    with pytest.raises(ScenarioError, match=r"^loop.duration: the run would need about [0-9.]+ GiB of memory \(5e\+07 samples "
                                            r"of 168 bytes of record, twice, .*; 16 GiB is available") as err:
        simulate(sc)
    assert "\n" not in str(err.value) and calls == []  # nothing allocated
    need = _memory.estimate(sc, sc.plant, design_of(sc, None), check_loop(sc))
    assert need["log"] == 5 * 10**7 * 168  # 21 numbers a sample: 6 n + 4 nc + n_theta (7) + 2 m + 2, n = nc = m = 1
    assert need["peak"] > 16 * 2**30 * _memory.SHARE


def test_the_cli_refuses_it_in_one_line(monkeypatch, capsys):
    monkeypatch.setattr(_memory, "available", lambda: 16 * 2**30)
    assert main(["run", "paper-single-link", "--set", "loop.duration=100000"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tvadapt: error: loop.duration: the run would need about ") and err.count("\n") == 1, err


def test_a_run_that_fits_is_let_through(monkeypatch):
    monkeypatch.setattr(_memory, "available", lambda: 16 * 2**30)
    assert simulate(_short("paper-single-link", 0.05)).status == "ok"


def test_available_memory_is_read():
    free = _memory.available()
    assert free is None or free > 0
