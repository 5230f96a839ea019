"""The controller's buffers as tables: every size, offset and view of them, in Python, in the compiled kernel and in C,
generated from one row per array.

A :class:`Row` names an array and its shape as expressions in the design's sizes (:data:`SIZES`: ``nc`` controlled
joints, ``N`` estimates, ``m`` model parameters, ``p`` the Taylor basis length) and the constants of
:data:`CONSTANTS`. From a table of rows come:

* its length (:func:`size`, and :func:`size_function` for the code compiled into the kernel), for the code that
  allocates the buffer;
* the views the kernel carves from it (:func:`views_source`: the body of a function numba compiles and inlines,
  each row a :func:`tvadapt.engine._views.vector_view` or a matrix of it at its offset);
* the C struct of pointers and the function that carves the buffer into it (:func:`c_struct`, :func:`c_carve`), and
  the C constants (:func:`c_defines`), for the exported law (tvadapt.export);

so a row added here is added everywhere at once, in the same order, and a test (tests/test_layout.py) compares each
generated layout with the table. The kernel checks the buffers' lengths against :func:`size` once at the step's entry
(compiled code has no bounds checks).
"""

from __future__ import annotations

import ast
from typing import NamedTuple

from ..equations._projection import PROJECT_WORK_ROWS

# the model prediction over the delay (L4): the commands in flight (at most MAX_SENT samples of lookahead) and the
# rows of its RK4 work space (kernel.model_prediction_into)
MAX_SENT, PREDICT_WORK_ROWS = 8, 12
CONSTANTS = {"PROJECT_WORK_ROWS": PROJECT_WORK_ROWS, "MAX_SENT": MAX_SENT, "PREDICT_WORK_ROWS": PREDICT_WORK_ROWS}
SIZES = ("nc", "N", "m", "p")


class Row(NamedTuple):
    name: str
    rows: str  # an expression in SIZES and CONSTANTS: the length of a vector, or the rows of a matrix
    cols: str = ""  # "" for a vector, else the columns of a row-major matrix
    doc: str = ""

    @property
    def length(self) -> str:
        return self.rows if not self.cols else f"({self.rows}) * ({self.cols})"


# control_step_into's scratch, in the order it is carved (kernel.control_step_into; law.c's tva_work)
CONTROL_WORK: tuple[Row, ...] = (
    Row("q", "nc", doc="the controlled joints' positions (predicted over the lookahead, (L1), (L4))"),
    Row("dq", "nc", doc="and velocities"),
    Row("e", "nc", doc="e = q - q_d"),
    Row("de", "nc", doc="de = dq - dq_d"),
    Row("s", "nc", doc="s = de + Lambda e"),
    Row("dqr", "nc", doc="dq_r = dq_d - Lambda e"),
    Row("ddqr", "nc", doc="ddq_r = ddq_d - Lambda de"),
    Row("x", "nc", doc="dq + dq_r, the inertia regressor's argument"),
    Row("robust", "nc", doc="the robust term rho sgn(s) (10)"),
    Row("sw", "nc", doc="sgn(s) or its boundary layer"),
    Row("u", "nc", doc="the torque (10)"),
    Row("Y1", "nc", "m", doc="Y1(q, dq, dq_r, ddq_r)"),
    Row("Y2", "nc", "m", doc="Y2(q, dq + dq_r)"),
    Row("Yf", "nc", "2 * nc", doc="the friction regressor"),
    Row("Phi", "nc", "N", doc="the design regressor Phi (10)"),
    Row("wb", "p", doc="the Taylor basis at t - t0"),
    Row("wi", "p", doc="its integral over the sample (15)-(17)"),
    Row("delta", "N", doc="the estimates' increment"),
    Row("stepped", "N", doc="the projected estimates (14)"),
    Row("PW", "PROJECT_WORK_ROWS", "N", doc="the projection's work"),
    Row("RW", "PROJECT_WORK_ROWS + 3", "N", doc="the interval reset's work"),
    Row("r_dphi", "m", doc="the residue bounds (5) at the elapsed time"),
    Row("r_ddphi", "m", doc="(7)"),
    Row("r_dd", "nc", doc="(9)"),
    Row("PR", "PREDICT_WORK_ROWS * nc + 2 * m + nc * nc", doc="the model prediction's RK4 work (L4)"),
)

# the real-time controller's float state (engine.pack.flat_state, kernel.state_view; the exported C's state struct):
# everything a step reads from the last one, then its scratch (the count, an integer, is a buffer of its own)
REALTIME_STATE: tuple[Row, ...] = (
    Row("theta", "N", doc="the estimates"),
    Row("t0", "1", doc="the current interval's start"),
    Row("qd", "nc", doc="the desired trajectory of the last step"),
    Row("dqd", "nc"),
    Row("ddqd", "nc"),
    Row("s", "nc", doc="s of the last step"),
    Row("robust", "nc", doc="the robust term of the last step"),
    Row("sent", "MAX_SENT * nc", doc="the commands in flight, oldest first: the state of the model prediction (L4)"),
    Row("theta_new", "N", doc="the step's new estimates, copied into theta"),
    Row("work", " + ".join(f"({r.length})" for r in CONTROL_WORK), doc="control_step_into's scratch (CONTROL_WORK)"),
)


def _value(expr: str, sizes: dict) -> int:
    """A row's expression (integers, names of SIZES and CONSTANTS, ``+``, ``*`` and parentheses) at these sizes."""
    names = {**CONSTANTS, **sizes}

    def ev(node) -> int:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int):
            return node.value
        if isinstance(node, ast.Name) and node.id in names:
            return int(names[node.id])
        if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Mult)):
            a, b = ev(node.left), ev(node.right)
            return a + b if isinstance(node.op, ast.Add) else a * b
        raise ValueError(f"engine.layout: {expr!r} is not a size expression")

    return ev(ast.parse(expr, mode="eval"))


def size(table: tuple[Row, ...], nc: int, N: int, m: int, p: int) -> int:
    """The buffer's length for these sizes."""
    sizes = dict(nc=int(nc), N=int(N), m=int(m), p=int(p))
    return sum(_value(r.length, sizes) for r in table)


def size_function(name: str, table: tuple[Row, ...], module: str):
    """``name(nc, N, m, p)``: the buffer's length as one expression (a plain function numba compiles, constants literal),
    defined as a function of ``module`` (so that the kernel's build compiles it with that module's functions)."""
    ns: dict = {"__name__": module}
    source = f"def {name}(nc, N, m, p):\n    return {_literal(size_source(table))}\n"
    exec(compile(source, f"<tvadapt.engine._layout: {name}>", "exec"), ns)  # the table's own expressions, not text from a file
    ns[name].__doc__ = f"The length of the buffer of tvadapt.engine._layout's table ({', '.join(r.name for r in table)})."
    return ns[name]


def size_source(table: tuple[Row, ...]) -> str:
    """The buffer's length as one expression in SIZES (for generated code)."""
    return " + ".join(f"({r.length})" for r in table)


def views_source(table: tuple[Row, ...], name: str, buffer: str = "W") -> str:
    """The source of ``name(W, nc, N, m, p)``: the table's rows as views of ``W``, returned as a tuple in the table's
    order (no copy); the constants are literals."""
    lines = [f"def {name}({buffer}, nc, N, m, p):",
             f'    """{buffer} carved by the table tvadapt.engine._layout (generated): {", ".join(r.name for r in table)}."""',
             "    o = 0"]
    for r in table:
        n = _literal(r.length)
        if r.cols:
            lines.append(f"    {r.name} = matrix_view(vector_view({buffer}, o, {n}), {_literal(r.rows)}, {_literal(r.cols)})")
        else:
            lines.append(f"    {r.name} = vector_view({buffer}, o, {n})")
        lines.append(f"    o = o + {n}")
    lines.append(f"    return {', '.join(r.name for r in table)}")
    return "\n".join(lines) + "\n"


def _literal(expr: str) -> str:
    for k, v in CONSTANTS.items():
        expr = expr.replace(k, str(v))
    return expr


def c_defines() -> str:
    """The constants as C macros (TVA_<NAME>)."""
    return "\n".join(f"#define TVA_{k} {v}" for k, v in CONSTANTS.items()) + "\n"


def c_struct(table: tuple[Row, ...], type_name: str) -> str:
    """A C struct of one ``double *`` per row (row-major matrices), named ``type_name``."""
    members = ", ".join(f"*{r.name}" for r in table)
    ctx = "    double *ctx; /* the model's data and scratch (a robot described as data), else 0 */\n"
    return f"typedef struct {{\n    double {members};\n{ctx}}} {type_name};\n"


def c_carve(table: tuple[Row, ...], struct: str, buffer: str = "W") -> str:
    """C statements pointing each member of ``struct`` (a pointer to the struct) at its row of ``buffer`` in turn,
    the sizes ``nc``, ``N``, ``m``, ``p`` in scope as C integers."""
    lines = []
    for r in table:
        lines.append(f"    {struct}->{r.name} = {buffer}; {buffer} += {_c_expr(r.length)};")
    return "\n".join(lines) + "\n"


def _c_expr(expr: str) -> str:
    for k in CONSTANTS:
        expr = expr.replace(k, f"TVA_{k}")
    return expr
