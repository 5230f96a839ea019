"""`tvadapt run` prints a short table of the run's figures; `--json` every metric (the same run, the same numbers)."""

import contextlib
import io
import json
import warnings

from tvadapt._cli import main

SHORT = ["--set", "loop.duration=0.4", "--set", "loop.settle_time=0.2"]


def _out(argv):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a diverged run's metrics overflow on the way (the CLI prints them as warnings)
        code = main(argv)
    return code, buf.getvalue()


def test_the_table_shows_the_json_metrics_of_the_same_run():
    code, table = _out(["run", "paper-two-link", "--controller", "pd-ff", *SHORT])
    assert code == 0
    code, text = _out(["run", "paper-two-link", "--controller", "pd-ff", "--json", *SHORT])
    assert code == 0
    m = json.loads(text)
    lines = table.splitlines()
    assert len(lines) <= 8  # short: a heading, the table's head and rule, one row per controlled joint, the pointer to --json
    row = next(line for line in lines if line.strip().startswith("pd-ff"))
    cells = row.split()
    # the controlled joint is link 1 (index 0): its figures as the JSON has them, to the table's precision
    assert cells[1] == "q1"
    assert float(cells[2]) == float(f"{m['peak_error_settled'][0]:.2e}")
    assert float(cells[3]) == float(f"{m['rms_error_settled'][0]:.2e}")
    assert float(cells[4]) == float(f"{m['peak_torque'][0]:.4g}")
    assert float(cells[5]) == float(f"{m['torque_variation_per_s'][0]:.4g}")
    assert cells[6] == m["status"] == "ok" and cells[7] == ("yes" if m["estimates_within_sets"] else "NO")
    assert "--json" in lines[-1]


def test_a_diverged_run_shows_its_status_and_message():
    code, table = _out(["run", "paper-single-link", "--controller", "pd-ff", "--set", "controllers.pd-ff.Kv=[1e6]",
                        "--set", "loop.duration=0.4", "--set", "loop.settle_time=0.1"])
    assert code == 1
    assert "diverged" in table and "refused its step" in table  # its torque past kernel.TORQUE_BOUND
