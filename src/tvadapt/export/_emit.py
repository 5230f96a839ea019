"""A designed controller as a C99 header and source: the law (``law.c``), the design's constants, the model's regressors.

The source is, in order: the design struct (one member per field of :data:`tvadapt.engine._pack.DESIGN_FIELDS`, the
one field table), the law (``law.c``, a transcription of tvadapt's step held to it bit for bit by the tests), the
model's two regressors (:mod:`._c_model`, translated from the model's own Python source), the design's values as
``static const`` arrays, and the public functions: ``<prefix>_init``, ``<prefix>_step`` (the desired trajectory from
its sines, as ``Controller.step``), ``<prefix>_step_desired`` (the desired trajectory given) and accessors. The state
is one caller-owned struct of fixed size; no globals, no heap, no I/O; only ``<math.h>``.
"""

from __future__ import annotations

import re
import textwrap
from importlib import resources
from typing import NamedTuple

import numpy as np

from ..engine import _layout as layout
from ..engine._pack import (
    BOOL,
    DESIGN_FIELDS,
    FLOAT,
    FMAT,
    FVEC,
    INT,
    IVEC,
    Prediction,
    Reset,
    compiled_trajectory,
    control_work_size,
    design_arrays,
)
from ._c_model import c_literal, model_function_c
from ._errors import ExportError

# the fields law.c reads (a field added to DESIGN_FIELDS without a change to law.c is refused, not ignored)
KNOWN_FIELDS = ("joints", "open_loop", "Kv", "lam", "Ts", "interval_samples", "interval", "reset", "coef_param", "coef_order",
                "fric_col", "friction_sign_dqr", "dist_joint", "dist_order", "theta0", "gamma", "gamma_safe", "centre",
                "half_width", "group", "eps", "q_exp", "n_groups", "dphi", "ddphi", "dd", "residue_elapsed", "order_phi",
                "order_d", "boundary_layer", "feedforward", "c_phi", "c_d", "pmax", "adapts", "des_offset", "des_A", "des_w",
                "des_ph", "des_r_start", "des_r_dur", "des_r_change", "lookahead", "reexpand", "prediction")


class ExportedC(NamedTuple):
    prefix: str
    header: str  # <prefix>.h
    source: str  # <prefix>.c
    n: int  # plant joints (the length of q, dq, tau)
    nc: int  # controlled joints
    N: int  # estimates
    theta_names: tuple[str, ...]
    sines: bool  # <prefix>_step exists (the desired trajectory is sines and ramps)


def c_prefix(text: str) -> str:
    """A C identifier from a scenario and controller name (``paper-two-link`` -> ``paper_two_link``)."""
    s = re.sub(r"[^A-Za-z0-9_]", "_", text).strip("_").lower()
    return s if s and not s[0].isdigit() else f"c_{s}"


def _snippet(name: str) -> str:
    return resources.files(__package__).joinpath(name).read_text()


def _struct() -> str:
    """The design struct, generated from DESIGN_FIELDS."""
    unknown = [f.name for f in DESIGN_FIELDS if f.name not in KNOWN_FIELDS]
    if unknown:
        raise ExportError(f"design field(s) {', '.join(unknown)}: not read by the C law (tvadapt/export/law.c); "
                          "the C export does not support them yet")
    lines = ["/* the design (generated from tvadapt.engine._pack.DESIGN_FIELDS) */", "typedef struct {"]
    for f in DESIGN_FIELDS:
        if f.kind == IVEC:
            lines.append(f"    const long long *{f.name};\n    long long {f.name}_n;")
        elif f.kind == FVEC:
            lines.append(f"    const double *{f.name};\n    long long {f.name}_n;")
        elif f.kind == FMAT:
            lines.append(f"    const double *{f.name};\n    long long {f.name}_rows, {f.name}_cols;")
        elif f.kind == FLOAT:
            lines.append(f"    double {f.name};")
        else:
            lines.append(f"    long long {f.name};")
    lines.append("} tva_design;")
    return "\n".join(lines) + "\n"


def _law_constants() -> str:
    """law.c's constants and its work struct, generated from tvadapt's own (the layout table, the coded choices, the
    projection's iteration caps), so that the C cannot disagree with the kernel on any of them."""
    from ..engine import _kernel as kernel
    from ..equations import _projection as projection
    lines = ["/* the law's constants and work struct (generated from tvadapt.engine._layout, engine._pack.Reset and",
             " * Prediction, equations._projection) */", layout.c_defines().rstrip()]
    lines += [f"#define TVA_{r.name} {r.code}" for r in Reset]
    lines += [f"#define TVA_{p.name} {p.code} /* prediction = {p.value!r} */" for p in Prediction]
    lines += [f"#define TVA_NEWTON_ITERS {projection._NEWTON_ITERS}", f"#define TVA_MU_ITERS {projection._MU_ITERS}",
              f"#define TVA_SHRINK_ITERS {projection._SHRINK_ITERS}",
              f"#define TVA_TORQUE_BOUND {c_literal(kernel.TORQUE_BOUND)} /* tvadapt.engine._kernel.TORQUE_BOUND */", ""]
    sent = layout.Row("sent", "MAX_SENT * nc")  # the state's (engine.layout.REALTIME_STATE), pointed at by the carve
    lines.append(layout.c_struct(layout.CONTROL_WORK + (sent,), "tva_work"))
    return "\n".join(lines)


def _recursive_constants() -> str:
    """recursive.c's names for the ctx layout of :mod:`tvadapt.models._recursive`, from its own constants."""
    from ..models import _recursive as R
    names = {"H_N": R.H_N, "H_M": R.H_M, "H_JOINT": R.H_JOINT, "H_GRAV": R.H_GRAV, "H_GCOL": R.H_GCOL, "H_GSTART": R.H_GSTART,
             "H_GSEL": R.H_GSEL, "H_E": R.H_E, "H_R": R.H_R, "H_PSI": R.H_PSI, "H_FLAGS": R.H_FLAGS, "H_QKEY": R.H_QKEY,
             "H_YF": R.H_YF, "H_V": R.H_V, "H_W": R.H_W, "H_A": R.H_A, "H_PHI": R.H_PHI, "JOINT_RECORD": R.JOINT_RECORD,
             "J_TYPE": R.J_TYPE, "J_AXIS": R.J_AXIS, "J_R": R.J_R, "J_P": R.J_P, "J_E0": R.J_E0, "J_E1": R.J_E1, "J_E2": R.J_E2,
             "F_KIN": R.F_KIN, "F_IPSI": R.F_IPSI}
    lines = ["/* the ctx layout of tvadapt.models._recursive (generated from its constants) */"]
    lines += [f"#define TVA_{k} {int(v)}" for k, v in names.items()]
    lines.append(f"#define TVA_REVOLUTE {c_literal(R.REVOLUTE)}")
    return "\n".join(lines) + "\n"


def _array(ctype: str, name: str, values) -> str:
    vals = list(values) or [0]  # C99 has no empty arrays: one unused element, the length member says 0
    fmt = c_literal if ctype == "double" else (lambda v: f"{int(v)}LL")
    body = ", ".join(fmt(v) for v in vals)
    return f"static const {ctype} {name}[{len(vals)}] = {{{body}}};"


def _constants(A) -> str:
    """The design's values as static const arrays and the one static const design."""
    arrays, inits = [], []
    for f in DESIGN_FIELDS:
        v = getattr(A, f.name)
        if f.kind == IVEC:
            arrays.append(_array("long long", f"tva_{f.name}", np.asarray(v).reshape(-1)))
            inits.append(f"tva_{f.name}, {np.asarray(v).size}")
        elif f.kind == FVEC:
            arrays.append(_array("double", f"tva_{f.name}", np.asarray(v).reshape(-1)))
            inits.append(f"tva_{f.name}, {np.asarray(v).size}")
        elif f.kind == FMAT:
            a = np.asarray(v)
            arrays.append(_array("double", f"tva_{f.name}", a.reshape(-1)))
            inits.append(f"tva_{f.name}, {a.shape[0]}, {a.shape[1]}")
        elif f.kind == FLOAT:
            inits.append(c_literal(v))
        elif f.kind in (INT, BOOL):
            inits.append(f"{int(v)}LL")
    body = ",\n    ".join(f"{i} /* {f.name} */" for i, f in zip(inits, DESIGN_FIELDS, strict=True))
    return "\n".join(arrays) + f"\n\nstatic const tva_design tva_D = {{\n    {body}\n}};\n"


def export_design(design, prefix: str, command: str = "") -> ExportedC:
    """The C header and source of ``design`` (a :class:`tvadapt.controllers._design.Design`)."""
    from ..engine._kernel import TORQUE_BOUND  # law.c's TVA_TORQUE_BOUND (tests/test_poison.py holds them equal)
    ctx = getattr(design.model, "context", None)
    if ctx is not None:  # a robot described as data: the recursive regressor (recursive.c) over a copy of its ctx
        if getattr(design.model, "context_module", "") != "tvadapt.models._recursive":
            raise ExportError(f"model {design.model.name!r}: its functions are {design.model.context_module} over data; the C "
                              "export supports tvadapt.models._recursive's only")
        ctx = np.array(ctx, dtype=float)
        from ..models._recursive import H_FLAGS
        flags = int(ctx[H_FLAGS])  # the caches start empty, as a new model's do
        ctx[flags:flags + 4] = 0.0
        models = [_recursive_constants(), _snippet("recursive.c")]
    else:
        models = [model_function_c(design.model, "regressor", "tva_regressor"),
                  model_function_c(design.model, "inertia_regressor", "tva_inertia_regressor")]
    sines = compiled_trajectory(design.desired)  # else only <prefix>_step_desired: the C evaluates sines and ramps only
    A = design_arrays(design)
    n, nc, N = int(A.open_loop.shape[0]), int(A.joints.shape[0]), int(A.theta0.shape[0])
    m, p = int(A.order_phi.shape[0]), int(A.pmax)
    nw = control_work_size(nc, N, m, p)
    P = prefix.upper()
    names = tuple(design.theta_names)
    made = f" by `{command}`" if command else ""
    first = f"{prefix}_step" if sines else f"{prefix}_step_desired"
    nctx = 0 if ctx is None else int(ctx.shape[0])
    ctx_member = f"\n    double ctx[{nctx}];             /* the robot as data: its model's constants, scratch and caches */" if nctx else ""
    listed = "".join("\n *   " + line for line in textwrap.wrap(", ".join(names) if names else "(none)", 100))
    if sines:
        step_doc = f"""/* {prefix}_step_desired with the scenario's desired trajectory, evaluated from its sines and ramps at t + lookahead Ts
 * (what tvadapt's Controller.step does). */
int {prefix}_step({prefix}_state *st, double t, const double *q, const double *dq, double *tau);
"""
    else:
        step_doc = ("/* (no <prefix>_step: the scenario's desired trajectory is not sines and ramps, so the caller gives it) */\n")
    header = f"""/* {prefix}.h: the controller {design.name!r}, exported from tvadapt{made}.
 * Generated: do not edit (export again). docs/export.md describes the functions.
 *
 * Call {prefix}_init once, then {first} once per sample period
 * {P}_TS with the measured positions and velocities of all {n} plant joint(s); it writes the
 * torques of all joints. The state is yours: one struct, no globals, no heap, no I/O (re-entrant: one state per
 * controller instance).
 *
 * Estimates ({N}), in order:{listed}
 */
#ifndef {P}_H
#define {P}_H

#define {P}_N_JOINTS {n}
#define {P}_N_CONTROLLED {nc}
#define {P}_N_ESTIMATES {N}
#define {P}_TS {c_literal(A.Ts)} /* {float(A.Ts)!r} s, the sample period */
#define {P}_TORQUE_BOUND {TORQUE_BOUND!r} /* the largest |torque| a step commands; more is refused (returns 3) */

typedef struct {{
    double theta[{max(N, 1)}];     /* the estimates */
    double theta_new[{max(N, 1)}];
    long long count;             /* samples since the interval started */
    double t0;                   /* the interval's start */
    double qd[{nc}], dqd[{nc}], ddqd[{nc}]; /* the desired trajectory of the last step */
    double s[{nc}];                /* s = de + Lambda e of the last step */
    double robust[{nc}];           /* the robust term rho sgn(s) of the last step */
    double sent[{layout.MAX_SENT * nc}];           /* the commands in flight, oldest first (prediction = "model", (L4)) */
    double work[{nw}];{ctx_member}
}} {prefix}_state;

/* the initial estimates, the interval started at t = 0 */
void {prefix}_init({prefix}_state *st);

{step_doc}
/* One sample of law (10) and the update (15)-(17) at time t, the desired trajectory given: desired[0..{nc - 1}] = qd,
 * [{nc}..{2 * nc - 1}] = dqd, [{2 * nc}..{3 * nc - 1}] = ddqd, at the time the torque applies (t + lookahead Ts).
 * tau[{n}] from q[{n}], dq[{n}]. Returns 1 after a step; 0 when t, q or dq is not finite: then neither the state nor
 * tau is touched (tvadapt's step refuses the same measurement); 3 when the step's torque would not be finite or exceed
 * {P}_TORQUE_BOUND in magnitude, or its new estimates would not be finite (a finite but absurd measurement): then
 * neither theta, count, t0, s, the robust term, the commands in flight nor tau is touched (tvadapt refuses it too). */
int {prefix}_step_desired({prefix}_state *st, double t, const double *q, const double *dq, const double *desired, double *tau);

/* the estimates ({P}_N_ESTIMATES), the robust term and s of the last step ({P}_N_CONTROLLED each) */
const double *{prefix}_estimates(const {prefix}_state *st);
const double *{prefix}_robust(const {prefix}_state *st);
const double *{prefix}_sliding(const {prefix}_state *st);

/* the name of estimate i (0 <= i < {P}_N_ESTIMATES), else 0 */
const char *{prefix}_estimate_name(int i);

#endif
"""
    copy = f"""        for (a = 0; a < {nc}; a++) {{
            st->qd[a] = desired[a];
            st->dqd[a] = desired[{nc} + a];
            st->ddqd[a] = desired[{2 * nc} + a];
        }}"""
    if sines:
        desired_code = f"""    if (desired == 0) {{
        double td = t + (double)tva_D.lookahead * tva_D.Ts;
        tva_sine_values(&tva_D, td, 0, st->qd);
        tva_sine_values(&tva_D, td, 1, st->dqd);
        tva_sine_values(&tva_D, td, 2, st->ddqd);
    }} else {{
{copy}
    }}"""
        step_def = f"""int {prefix}_step({prefix}_state *st, double t, const double *q, const double *dq, double *tau) {{
    return tva_step(st, t, q, dq, 0, tau);
}}

"""
    else:
        desired_code, step_def = copy.replace("        ", "    ", 1), ""
    ctx_init = f"\n    for (i = 0; i < {nctx}; i++) st->ctx[i] = tva_ctx0[i];" if nctx else ""
    name_list = ", ".join('"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"' for s in names) or '""'
    api = f"""
/* ---------------------------------------------------------------------------------------------------------------
 * the public functions
 * --------------------------------------------------------------------------------------------------------------- */

static const char *const tva_names[{max(N, 1)}] = {{{name_list}}};

static void tva_carve({prefix}_state *st, tva_work *K) {{
    double *W = st->work;
    const long long nc = {nc}, N = {N}, m = {m}, p = {p};
    (void)nc; (void)N; (void)m; (void)p;
{layout.c_carve(layout.CONTROL_WORK, "K").rstrip()}
    K->sent = st->sent; /* the commands in flight: the state's (engine.layout.REALTIME_STATE) */
    K->ctx = {"st->ctx" if nctx else "0"};
}}

void {prefix}_init({prefix}_state *st) {{
    long long i;
    for (i = 0; i < {max(N, 1)}; i++) {{
        st->theta[i] = i < {N} ? tva_theta0[i] : 0.0;
        st->theta_new[i] = 0.0;
    }}
    st->count = 0;
    st->t0 = 0.0;
    for (i = 0; i < {nc}; i++) st->qd[i] = st->dqd[i] = st->ddqd[i] = st->s[i] = st->robust[i] = 0.0;
    for (i = 0; i < {layout.MAX_SENT * nc}; i++) st->sent[i] = 0.0;
    for (i = 0; i < {nw}; i++) st->work[i] = 0.0;{ctx_init}
}}

static int tva_step({prefix}_state *st, double t, const double *q, const double *dq, const double *desired, double *tau) {{
    tva_work K;
    double t0 = st->t0;
    long long a, c, count;
    int ok = isfinite(t);
    for (a = 0; a < {n}; a++) ok = ok && isfinite(q[a]) && isfinite(dq[a]);
    if (desired != 0)
        for (a = 0; a < {3 * nc}; a++) ok = ok && isfinite(desired[a]);
    if (!ok) return 0;
{desired_code}
    tva_carve(st, &K);
    count = tva_control_step(&tva_D, &K, st->theta_new, st->theta, st->count, &t0, st->qd, st->dqd, st->ddqd, q, dq, tau,
                             st->s, st->robust);
    if (count < 0) return 3; /* refused: the torque or the estimates would not be finite, or |tau| > TVA_TORQUE_BOUND */
    st->count = count;
    for (c = 0; c < {N}; c++) st->theta[c] = st->theta_new[c];
    st->t0 = t0;
    return 1;
}}

{step_def}int {prefix}_step_desired({prefix}_state *st, double t, const double *q, const double *dq, const double *desired, double *tau) {{
    return tva_step(st, t, q, dq, desired, tau);
}}

const double *{prefix}_estimates(const {prefix}_state *st) {{ return st->theta; }}

const double *{prefix}_robust(const {prefix}_state *st) {{ return st->robust; }}

const double *{prefix}_sliding(const {prefix}_state *st) {{ return st->s; }}

const char *{prefix}_estimate_name(int i) {{ return i >= 0 && i < {N} ? tva_names[i] : 0; }}
"""
    model_c = "\n".join(models)
    ipow = _snippet("ipow.c") if "tva_ipow(" in model_c else ""
    source = "\n".join([
        f"/* {prefix}.c: the controller {design.name!r}, exported from tvadapt{made}. Generated: do not edit. */",
        "#include <math.h>", "", f'#include "{prefix}.h"', "",
        _struct(),
        "static void tva_regressor(double *ctx, const double *q, const double *dq, const double *dqr, const double *ddqr, "
        "double *out);",
        "static void tva_inertia_regressor(double *ctx, const double *q, const double *x, double *out);", "",
        _law_constants(), _snippet("law.c"), _snippet("sines.c") if sines else "", ipow, model_c,
        "/* the design's values */", _constants(A),
        _array("double", "tva_ctx0", ctx) + "  /* the robot as data: the model's ctx as exported */" if nctx else "", api])
    return ExportedC(prefix, header, source, n, nc, N, names, sines)
