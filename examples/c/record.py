"""Writes measurements.txt (a recorded closed-loop run of paper-two-link with faults on the measurement: resolver
quantisation, noise, spikes; 1 s, 500 samples, then one NaN sample) and torques.expected.txt (what tvadapt's own
compiled ``Controller.step`` gives on them, with NaN torques where the step refuses the sample, as main.c writes).

    python examples/c/record.py
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

import tvadapt
from tvadapt._files import write_text_atomic
from tvadapt.scenarios._io import with_settings

HERE = Path(__file__).resolve().parent
FAULTS = {"loop.duration": 1.0, "loop.position_noise": 1e-4, "loop.spike_probability": 0.01, "loop.spike_size": 0.01}


def record() -> None:
    sc = with_settings(tvadapt.scenario("paper-two-link"), FAULTS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tvadapt._errors.BoundExceededWarning)  # the spikes exceed the declared c_r
        run = tvadapt.simulate(sc)
    rows = np.column_stack([run.t, run.q_meas, run.dq_meas])
    bad = rows[-1].copy()
    bad[0] += sc.loop.Ts
    bad[1] = np.nan  # a measurement the controller refuses
    rows = np.vstack([rows, bad])
    ctl = tvadapt.make_controller(sc)
    out = []
    for r in rows:
        try:
            tau = ctl.step(float(r[0]), r[1:3].copy(), r[3:5].copy())
        except ValueError:  # not finite: refused, the state left
            tau = np.full(2, np.nan)
        out.append(tau)
    fmt = lambda a: " ".join(f"{v:.17g}" for v in a)  # noqa: E731
    write_text_atomic(HERE / "measurements.txt", "".join(fmt(r) + "\n" for r in rows))
    write_text_atomic(HERE / "torques.expected.txt", "".join(fmt(t) + "\n" for t in out))


if __name__ == "__main__":
    record()
