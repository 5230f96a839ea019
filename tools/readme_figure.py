"""The README's figure: link 1's peak tracking error and the torque variation of every controller on the resolver twin (`paper-two-link`), each with
the gains `tvadapt design` gave it (the built-in file's).

    PYTHONPATH=src python tools/readme_figure.py            # writes docs/figures/readme_comparison.png

The legend gives each controller's peak error after settling (the metric `peak_error_settled`, link 1), the same
numbers as `out/summary.md` of `make reproduce`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import tvadapt
from tvadapt._files import write_atomic
from tvadapt.output._mpl import pyplot

SCENARIO = "paper-two-link"
OUT = Path(__file__).resolve().parents[1] / "docs" / "figures" / "readme_comparison.png"


def main() -> int:
    plt = pyplot()
    sc = tvadapt.scenario(SCENARIO)
    rows = []
    for c in tvadapt.CONTROLLER_NAMES:
        m = tvadapt.simulate(sc, c, progress=False).metrics()
        rows.append((c, m["peak_error_settled"][0], m["torque_variation_per_s"][0]))
        print(f"{c}: peak error after settling {rows[-1][1]:.3g} rad, torque variation {rows[-1][2]:.4g} N m/s", file=sys.stderr)
    rows.sort(key=lambda r: r[1])
    names = [r[0] for r in rows]
    y = np.arange(len(rows))[::-1]
    fig, (a, b) = plt.subplots(1, 2, figsize=(9.0, 3.0), layout="constrained", sharey=True)
    best = ["tab:green" if i == 0 else "tab:blue" for i in range(len(rows))]
    a.barh(y, [r[1] for r in rows], color=best)
    a.set_xscale("log")
    a.set_xlabel("peak link-1 error after settling (rad, log scale; shorter is better)")
    b.barh(y, [r[2] for r in rows], color="tab:gray")
    b.set_xscale("log")
    b.set_xlabel("torque variation (N m/s, log; the chattering)")
    a.set_yticks(y, names)
    for yi, r in zip(y, rows, strict=True):
        a.text(r[1], yi, f" {r[1]:.2g}", va="center", fontsize=8)
        b.text(r[2], yi, f" {r[2]:.2g}", va="center", fontsize=8)
    for ax in (a, b):
        ax.set_xlim(right=ax.get_xlim()[1] * 4)
    fig.suptitle(f"{SCENARIO} (two-link arm, resolver, differenced velocity, torque limits): every controller designed by "
                 "tvadapt design", fontsize=9)
    write_atomic(OUT, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    print(OUT)
    return 0


if __name__ == "__main__":
    sys.exit(main())
