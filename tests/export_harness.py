"""The exported C, compiled by the system compiler and loaded through ctypes, as the law of tvadapt's own closed loop.

``law_library`` compiles an export with a small test-only shim: ``tva_shim_law`` has the C signature of the kernel's
law (``tvadapt.engine._fnptr.LAW_C_ARGS``), steps the exported controller (its state in the shim, the one global of
this test harness, not of the export) and writes its estimates, s and robust term back into the loop's state buffer,
so the loop logs the C's values. ``c_run`` runs ``tvadapt.simulate`` with that address in the law's slot: the whole
compiled loop (sensing, faults, delay, actuator, plant RK4) around the C law.
"""

from __future__ import annotations

import ctypes
import hashlib
import shutil
import subprocess
from pathlib import Path

import numpy as np

from tvadapt.engine import _build as engine_build

CC = shutil.which("gcc") or shutil.which("cc")
FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")
NO_CONTRACT = FLAGS + ("-ffp-contract=off",)

NO_STEP = r"""
static int tva_no_step(%s_state *st, double t, const double *q, const double *dq, double *tau) {
    (void)st; (void)t; (void)q; (void)dq; (void)tau;
    return 3; /* no desired trajectory of sines in this export */
}

"""

SHIM = r"""
#include "{p}.c" /* one translation unit: the export as written, then the shim */
static {p}_state tva_shim_state;
{nostep}
long long tva_shim_law(double *F, long long nF, long long *I, long long nI, double *S, long long nS, long long *C, long long nC,
                       double t, double *q, long long nq, double *dq, long long ndq, double *tau, long long ntau,
                       long long *fns, long long nfns, double *desired, long long rows, long long cols) {{
    const int N = {P}_N_ESTIMATES, nc = {P}_N_CONTROLLED;
    int r, i;
    (void)F; (void)nF; (void)I; (void)nI; (void)nS; (void)nC; (void)nq; (void)ndq; (void)ntau; (void)fns; (void)nfns; (void)cols;
    r = rows ? {p}_step_desired(&tva_shim_state, t, q, dq, desired, tau) : {step}(&tva_shim_state, t, q, dq, tau);
    for (i = 0; i < N; i++) S[i] = tva_shim_state.theta[i];
    S[N] = tva_shim_state.t0;
    C[0] = tva_shim_state.count;
    for (i = 0; i < nc; i++) {{
        S[N + 1 + 3 * nc + i] = tva_shim_state.s[i];
        S[N + 1 + 4 * nc + i] = tva_shim_state.robust[i];
    }}
    return r;
}}

void tva_shim_reset(void) {{ {p}_init(&tva_shim_state); }}

int tva_shim_step(double t, const double *q, const double *dq, double *tau) {{ return {step}(&tva_shim_state, t, q, dq, tau); }}

int tva_shim_step_desired(double t, const double *q, const double *dq, const double *desired, double *tau) {{
    return {p}_step_desired(&tva_shim_state, t, q, dq, desired, tau);
}}

const double *tva_shim_estimates(void) {{ return {p}_estimates(&tva_shim_state); }}

const double *tva_shim_robust(void) {{ return {p}_robust(&tva_shim_state); }}
"""


def compile_export(ex, workdir: Path, flags=FLAGS, extra=(), shim: bool = True) -> Path:
    """``ex`` (an ExportedC) written into ``workdir`` and compiled to a shared library (with the shim); its path.
    The same export and flags compile once per directory (the library is named by their hash)."""
    key = hashlib.sha256((ex.header + ex.source + " ".join(flags + tuple(extra)) + str(shim)).encode()).hexdigest()[:12]
    d = workdir / f"{ex.prefix}_{key}"
    lib = d / f"lib{ex.prefix}.so"
    if lib.exists():
        return lib
    d.mkdir(parents=True, exist_ok=True)
    (d / f"{ex.prefix}.h").write_text(ex.header)
    (d / f"{ex.prefix}.c").write_text(ex.source)
    srcs = [str(d / f"{ex.prefix}.c")]
    if shim:
        srcs = [str(d / "shim.c")]
        (d / "shim.c").write_text(SHIM.format(p=ex.prefix, P=ex.prefix.upper(), step=f"{ex.prefix}_step" if ex.sines else "tva_no_step",
                                            nostep="" if ex.sines else NO_STEP % ex.prefix))
        cmd = [CC, *flags, *extra, "-fPIC", "-shared", "-o", str(lib), *srcs, "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed:\n{done.stderr}")
    return lib


class Law:
    """A compiled export with the shim, loaded: its law's address for the loop, and its step for direct calls."""

    def __init__(self, lib: Path, ex):
        self.ex = ex
        self.lib = ctypes.CDLL(str(lib))
        self.address = ctypes.cast(self.lib.tva_shim_law, ctypes.c_void_p).value
        P = ctypes.POINTER(ctypes.c_double)
        self.lib.tva_shim_step.argtypes = [ctypes.c_double, P, P, P]
        self.lib.tva_shim_step.restype = ctypes.c_int
        self.lib.tva_shim_step_desired.argtypes = [ctypes.c_double, P, P, P, P]
        self.lib.tva_shim_step_desired.restype = ctypes.c_int
        self.lib.tva_shim_estimates.restype = P
        self.lib.tva_shim_robust.restype = P

    def reset(self) -> None:
        self.lib.tva_shim_reset()

    def step(self, t, q, dq, desired=None):
        """(return code, tau, estimates, robust term) of the exported step (``<prefix>_step_desired`` with ``desired``,
        the (3, nc) rows q_d, dq_d, ddq_d)."""
        P = ctypes.POINTER(ctypes.c_double)
        q = np.ascontiguousarray(q, float)
        dq = np.ascontiguousarray(dq, float)
        tau = np.full(self.ex.n, -12345.0)
        if desired is None:
            r = self.lib.tva_shim_step(float(t), q.ctypes.data_as(P), dq.ctypes.data_as(P), tau.ctypes.data_as(P))
        else:
            rows = np.ascontiguousarray(desired, float)
            r = self.lib.tva_shim_step_desired(float(t), q.ctypes.data_as(P), dq.ctypes.data_as(P), rows.ctypes.data_as(P),
                                               tau.ctypes.data_as(P))
        th = np.ctypeslib.as_array(self.lib.tva_shim_estimates(), (max(self.ex.N, 1),))[:self.ex.N].copy()
        rb = np.ctypeslib.as_array(self.lib.tva_shim_robust(), (self.ex.nc,)).copy()
        return r, tau, th, rb


def c_run(monkeypatch, law: Law, sc, controller=None):
    """``tvadapt.simulate(sc, controller)`` with the exported C as the loop's law (compiled loop)."""
    import tvadapt
    law.reset()
    with monkeypatch.context() as mp:
        mp.setattr(engine_build.Engine, "fns", property(lambda self: np.array(tuple(self._models) + (law.address,), dtype=np.int64)))
        return tvadapt.simulate(sc, controller, engine="compiled")


def assert_same_run(ref, got, what: str) -> None:
    """The two runs bitwise equal: status, length, torques (commanded and applied), estimates, s, robust term, state."""
    assert got.status == ref.status, f"{what}: status {got.status} ({got.message}) vs {ref.status} ({ref.message})"
    for f in ("tau_cmd", "tau", "theta", "s", "robust", "q", "dq"):
        a, b = getattr(ref, f), getattr(got, f)
        assert a.shape == b.shape, f"{what}: {f} shapes {a.shape} vs {b.shape}"
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        if not same.all():
            k = int(np.argwhere(~same)[0][0])
            raise AssertionError(f"{what}: {f} differs first at sample {k}: C {b[k]} vs tvadapt {a[k]} "
                                 f"(max |diff| {np.nanmax(np.abs(a - b)):.3g})")
