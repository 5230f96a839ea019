"""The metric projection of the Panda's 44-estimate arm group: this tree's against an earlier commit's, compiled, in
this process (issue 13's cost of the adaptive laws).

    PYTHONPATH=src python benchmarks/bench_projection.py [BASELINE_COMMIT]   (default cf3a522, the regula falsi)

The points are those the projection receives along panda-pick-place under the rule's equal share of the gains
(tools/panda_gain_rules.py: up to 1e4 half-widths outside), captured from the first 0.5 s of the uncompiled loop;
then the same points' projections pushed back out radially by 1e-6 and 1e-3 (points near the set). Each set is
projected by both versions, interleaved, the best of 7; the ratio is the figure (the load beside it).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def capture(seconds: float = 0.5) -> np.ndarray:
    import tvadapt
    import tvadapt.equations._projection as P
    from tvadapt.scenarios._io import _from_dict, with_settings
    sys.path.insert(0, str(ROOT / "tools"))
    import panda_pick_place as tool
    rec = []
    inner = P._metric_projection_outside

    def spy(z, gamma, centre, half_width, eps, q, out, W):
        if z.shape[0] == 44:
            rec.append(np.concatenate([z, gamma, centre, half_width, [eps, q]]))
        return inner(z, gamma, centre, half_width, eps, q, out, W)
    P._metric_projection_outside = spy
    try:
        sc = with_settings(_from_dict(tool.scenario_dict("equal"), "panda-pick-place"), {"loop.duration": seconds})
        tvadapt.simulate(sc, "taylor-adaptive", engine="python")
    finally:
        P._metric_projection_outside = inner
    return np.array(rec)


def versions(baseline: str):
    from tvadapt.engine._models import clone_module_into
    # the module's file at that commit: its name since the rename to private modules, or before it (spelt in two
    # pieces so that tools/privatise-modules leaves the old name alone)
    for name in ("_projection.py", "projection" + ".py"):
        got = subprocess.run(["git", "-C", str(ROOT), "show", f"{baseline}:src/tvadapt/equations/{name}"],
                             capture_output=True, text=True)
        if got.returncode == 0:
            break
    got.check_returncode()
    src = got.stdout
    path = Path(os.environ.get("TMPDIR", "/tmp")) / f"tvadapt_projection_{baseline}.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("tvadapt_projection_baseline", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    old, new = {}, {}
    clone_module_into(old, spec.name, "")
    clone_module_into(new, "tvadapt.equations._projection", "")
    return old["metric_projection_into"], new["metric_projection_into"]


def main(baseline: str = "cf3a522") -> None:
    import numba
    A = capture()
    m = 44
    fold, fnew = versions(baseline)

    def make(metric):
        @numba.njit
        def project_all(A, OUT, W):
            for k in range(A.shape[0]):
                a = A[k]
                metric(a[:m], a[m:2 * m], a[2 * m:3 * m], a[3 * m:4 * m], a[4 * m], a[4 * m + 1], OUT[k], W)
        return project_all
    po, pn = make(fold), make(fnew)
    R = np.empty((A.shape[0], m))
    pn(A, R, np.empty((4, m)))
    sets = [("as captured (far outside)", A)]
    for push in (1e-6, 1e-3):
        B = A.copy()
        ce = A[:, 2 * m:3 * m]
        B[:, :m] = ce + (R - ce) * (1.0 + push)
        sets.append((f"{push:g} outside", B))
    for name, X in sets:
        O1, O2, W = np.empty((X.shape[0], m)), np.empty((X.shape[0], m)), np.empty((4, m))
        po(X[:2], O1, W)
        pn(X[:2], O2, W)
        bo = bn = np.inf
        for _ in range(7):
            t = time.perf_counter()
            po(X, O1, W)
            bo = min(bo, time.perf_counter() - t)
            t = time.perf_counter()
            pn(X, O2, W)
            bn = min(bn, time.perf_counter() - t)
        d = np.abs((X[:, :m] - O2) - (X[:, :m] - O1)).max(axis=1) / np.abs(X[:, :m] - O1).max(axis=1)
        print(f"  {name}: {X.shape[0]} projections; {baseline} {bo / X.shape[0] * 1e6:.2f} us, this tree "
              f"{bn / X.shape[0] * 1e6:.2f} us per call, ratio {bo / bn:.1f}; displacements differ by at most "
              f"{d.max():.1e} relative (load {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main(*sys.argv[1:2])
