"""The controller's buffers come from one table (tvadapt.engine._layout): every generated layout against it.

The kernel's views (the generated ``control_views``, run by Python on a buffer holding its own indices), the sizes the
allocating code uses, the offset the real-time controller reads the commands in flight at, and the exported C's carve
(compiled and run, printing each member's offset) are each compared with the table's rows: their order, offsets and
shapes. A row added to the table moves every one of them together; a layout written by hand beside it would fail here.
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tvadapt.engine import _kernel as kernel
from tvadapt.engine import _layout as layout
from tvadapt.engine._pack import control_work_size, flat_state, realtime_state_size

sizes = st.tuples(st.integers(1, 9), st.integers(0, 40), st.integers(1, 50), st.integers(1, 6))


def expected(nc, N, m, p, table=layout.CONTROL_WORK):
    """(name, offset, shape) of each row, computed here from the table's expressions."""
    env = dict(layout.CONSTANTS, nc=nc, N=N, m=m, p=p)
    out, o = [], 0
    for r in table:
        rows = eval(r.rows, {}, env)
        shape = (rows, eval(r.cols, {}, env)) if r.cols else (rows,)
        out.append((r.name, o, shape))
        o += int(np.prod(shape))
    return out, o


@settings(max_examples=40, deadline=None)
@given(sizes)
def test_the_kernels_views_are_the_tables_rows(dims):
    nc, N, m, p = dims
    rows, total = expected(nc, N, m, p)
    assert control_work_size(nc, N, m, p) == total == layout.size(layout.CONTROL_WORK, nc, N, m, p)
    W = np.arange(total, dtype=float)
    views = kernel.control_views(W, nc, N, m, p)
    assert len(views) == len(rows)
    for v, (name, o, shape) in zip(views, rows, strict=True):
        assert v.shape == shape, name
        if v.size:
            assert v.reshape(-1)[0] == o and v.reshape(-1)[-1] == o + v.size - 1, name
    state, total_state = expected(nc, N, m, p, layout.REALTIME_STATE)
    assert realtime_state_size(nc, N, m, p) == total_state
    assert dict((n, shape) for n, _, shape in state)["work"] == (total,)
    S = np.arange(total_state, dtype=float)
    for v, (name, o, shape) in zip(kernel.state_views(S, nc, N, m, p), state, strict=True):
        assert v.shape == shape and (v.size == 0 or v[0] == o), name


def test_the_step_unpacks_the_views_in_the_tables_order():
    """control_step_into and state_view name the views in their tables' order (read from their source), and the
    real-time state built in Python (flat_state) holds each row at its table offset."""
    import ast
    import inspect
    for fn, table in ((kernel.control_step_into, layout.CONTROL_WORK), (kernel.state_view, layout.REALTIME_STATE)):
        tree = ast.parse(inspect.getsource(fn).lstrip())
        targets = [n for n in ast.walk(tree) if isinstance(n, ast.Assign) and isinstance(n.value, ast.Call)
                   and getattr(n.value.func, "id", "") in ("control_views", "state_views")]
        assert len(targets) == 1, fn.__name__
        names = [e.id for e in targets[0].targets[0].elts]
        assert names == [r.name for r in table], fn.__name__
    import tvadapt
    D = tvadapt.make_controller("paper-two-link").design
    S, C, R = flat_state(D)
    rows, _ = expected(D.joints.shape[0], D.n_theta, len(D.order_phi), int(D.pmax), layout.REALTIME_STATE)
    for name, o, shape in rows:
        v = getattr(R, name)
        assert v.shape == shape and (v.size == 0 or np.shares_memory(v, S)), name
        if v.size:
            assert v.__array_interface__["data"][0] - S.__array_interface__["data"][0] == 8 * o, name


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
def test_the_c_carve_is_the_tables_rows(tmp_path):
    """The generated C struct and carve, compiled with a main that prints each member's offset from the buffer."""
    nc, N, m, p = 3, 11, 7, 4
    rows, total = expected(nc, N, m, p)
    main = "\n".join(f'    printf("{r.name} %ld\\n", (long)(K.{r.name} - buf));' for r in layout.CONTROL_WORK)
    src = (f"#include <stdio.h>\n{layout.c_defines()}{layout.c_struct(layout.CONTROL_WORK, 'tva_work')}\n"
           f"static double buf[{total}];\nint main(void) {{\n    tva_work K;\n    tva_work *k = &K;\n    double *W = buf;\n"
           f"    const long long nc = {nc}, N = {N}, m = {m}, p = {p};\n    (void)nc; (void)N; (void)m; (void)p;\n"
           f"{layout.c_carve(layout.CONTROL_WORK, 'k')}{main}\n    return 0;\n}}\n")
    (tmp_path / "carve.c").write_text(src)
    cc = shutil.which("cc") or shutil.which("gcc")
    subprocess.run([cc, "-std=c99", "-Wall", "-Werror", "-o", str(tmp_path / "carve"), str(tmp_path / "carve.c")], check=True)
    out = subprocess.run([str(tmp_path / "carve")], capture_output=True, text=True, check=True).stdout.split("\n")
    got = [(line.split()[0], int(line.split()[1])) for line in out if line]
    assert got == [(n, o) for n, o, _ in rows]
