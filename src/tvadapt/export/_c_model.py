"""A model's regressors as C99, translated from the very Python source numba compiles (one source of truth).

The law needs two of the model contract's functions (:mod:`tvadapt.models._base`): ``regressor`` (Y1 of (2)) and
``inertia_regressor`` (Y2 of (2)). Built-in models (:mod:`tvadapt.models._two_link`, ...) and the models derived from a
Lagrangian (:mod:`tvadapt.models.symbolic`, printed by SymPy as straight-line NumPy code) are written in one form:
scalar assignments, ``np.sin``/``np.cos``/..., constant subscripts into the inputs and the output. Their ``_into``
form (:func:`tvadapt.engine._models.into_source`, what the kernel's cfunc compiles) is translated here statement by
statement into C, every Python operation one C operation in the same order (fully parenthesised), so the C gives
the same bits as the compiled model. Anything outside that form is a one-line :class:`ExportError` naming the
construct.
"""

from __future__ import annotations

import ast
import inspect
import math
from typing import NoReturn

from ..engine._models import into_source
from ._errors import ExportError

# the model contract's inputs of the two functions the law calls (engine.models._ARGS)
SIGNATURES = {"regressor": ("q", "dq", "dqr", "ddqr"), "inertia_regressor": ("q", "x")}
_FUNCS = {"sin": "sin", "cos": "cos", "tan": "tan", "sqrt": "sqrt", "exp": "exp", "log": "log", "arctan2": "atan2",
          "atan2": "atan2", "arcsin": "asin", "arccos": "acos", "arctan": "atan", "asin": "asin", "acos": "acos",
          "atan": "atan", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh", "abs": "fabs", "fabs": "fabs", "sign": "tva_sign"}
_OPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}


def c_literal(x: float) -> str:
    """A double as a C literal with the same value (hexadecimal floating constants are exact; C99)."""
    x = float(x)
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "HUGE_VAL" if x > 0 else "(-HUGE_VAL)"
    return x.hex() if x != int(x) or abs(x) >= 2.0**53 else f"{x:.1f}"


def _int_constant(node) -> int | None:
    """The value of an integer literal, or of a negated one (``x ** -2``), else None."""
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        k = _int_constant(node.operand)
        return None if k is None else -k
    if isinstance(node, ast.Constant) and isinstance(node.value, int) and not isinstance(node.value, bool):
        return node.value
    return None


class _Translator:
    def __init__(self, model_name: str, fname: str, arrays: dict[str, tuple[int, ...]]):
        self.where = f"model {model_name!r}: {fname}"
        self.arrays = dict(arrays)  # name -> shape (the inputs and the output, and names bound to them)
        self.alias: dict[str, str] = {}
        self.scalars: set[str] = set()
        self.lines: list[str] = []
        self.tmp = 0
        self.used: set[str] = set()

    def fail(self, node, what: str) -> NoReturn:
        raise ExportError(f"{self.where}: line {getattr(node, 'lineno', '?')}: {what} is not supported by the C export "
                          "(it translates scalar assignments, np.sin/np.cos/... and constant subscripts)")

    def index(self, node) -> int:
        if isinstance(node, ast.Constant) and isinstance(node.value, int) and not isinstance(node.value, bool):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return -self.index(node.operand)
        self.fail(node, f"the subscript {ast.unparse(node)!r} (not a constant)")
        return 0

    def element(self, node: ast.Subscript) -> str:
        base = node.value
        name = self.alias.get(base.id, base.id) if isinstance(base, ast.Name) else ""
        if name not in self.arrays:
            self.fail(node, f"the subscript of {ast.unparse(base)!r} (not an input or the output)")
        shape = self.arrays[name]
        self.used.add(name)
        idx = node.slice.elts if isinstance(node.slice, ast.Tuple) else [node.slice]
        ks = [self.index(i) for i in idx]
        if len(ks) != len(shape):
            self.fail(node, f"{ast.unparse(node)!r} ({len(ks)} indices into an array of {len(shape)} dimension(s))")
        for k, d in zip(ks, shape, strict=True):
            if not 0 <= k < d:
                self.fail(node, f"the index {k} of {ast.unparse(node)!r} (outside 0..{d - 1})")
        flat = ks[0] if len(ks) == 1 else ks[0] * shape[1] + ks[1]
        return f"{name}[{flat}]"

    def expr(self, node) -> str:
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return c_literal(node.value)
        if isinstance(node, ast.Name):
            if node.id in self.scalars:
                return node.id
            if node.id in ("pi",):
                return c_literal(math.pi)
            self.fail(node, f"the name {node.id!r} (not assigned before as a number)")
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in ("np", "numpy", "math"):
            if node.attr == "pi":
                return c_literal(math.pi)
            if node.attr == "e":
                return c_literal(math.e)
        if isinstance(node, ast.Subscript):
            return self.element(node)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return f"(-{self.expr(node.operand)})"
            if isinstance(node.op, ast.UAdd):
                return self.expr(node.operand)
        if isinstance(node, ast.BinOp):
            if type(node.op) in _OPS:
                return f"({self.expr(node.left)} {_OPS[type(node.op)]} {self.expr(node.right)})"
            if isinstance(node.op, ast.Pow):
                r = node.right
                k = _int_constant(r)
                if k is not None:
                    # numba's integer power: exponentiation by squaring (tva_ipow does the same multiplications)
                    return f"tva_ipow({self.expr(node.left)}, {k})"
                return f"pow({self.expr(node.left)}, {self.expr(r)})"
        if isinstance(node, ast.Call) and not node.keywords:
            f = node.func
            name = None
            if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id in ("np", "numpy", "math"):
                name = f.attr
            elif isinstance(f, ast.Name) and f.id == "abs":
                name = "abs"
            if name in _FUNCS:
                return f"{_FUNCS[name]}({', '.join(self.expr(a) for a in node.args)})"
        self.fail(node, f"the expression {ast.unparse(node)!r}")
        return ""

    def assign_to(self, target, value: str) -> None:
        if isinstance(target, ast.Name):
            if target.id in self.arrays or target.id in self.alias:
                self.fail(target, f"re-binding the array {target.id!r}")
            if target.id in self.scalars:
                self.lines.append(f"    {target.id} = {value};")
            else:
                self.scalars.add(target.id)
                self.lines.append(f"    double {target.id} = {value};")
        elif isinstance(target, ast.Subscript):
            el = self.element(target)
            if el.split("[")[0] != "out":
                self.fail(target, f"writing into the input {ast.unparse(target.value)!r}")
            self.lines.append(f"    {el} = {value};")
        else:
            self.fail(target, f"the assignment target {ast.unparse(target)!r}")

    def fresh(self) -> str:
        self.tmp += 1
        return f"tva_t{self.tmp}"

    def statement(self, st) -> None:
        if isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant) and isinstance(st.value.value, str):
            return  # a docstring
        if isinstance(st, ast.Assign):
            tgt = st.targets
            if len(tgt) == 1 and isinstance(tgt[0], ast.Name) and isinstance(st.value, ast.Name) and st.value.id == "_out":
                self.alias[tgt[0].id] = "out"
                return
            if len(tgt) == 1 and isinstance(tgt[0], ast.Tuple):
                vals = st.value.elts if isinstance(st.value, ast.Tuple) else None
                if vals is None or len(vals) != len(tgt[0].elts):
                    self.fail(st, "an unpacking assignment not of a tuple of the same length")
                tmps = []
                for v in vals:
                    t = self.fresh()
                    self.lines.append(f"    const double {t} = {self.expr(v)};")
                    tmps.append(t)
                for t, name in zip(tmps, tgt[0].elts, strict=True):
                    self.assign_to(name, t)
                return
            value = self.expr(st.value)
            if len(tgt) > 1:
                t = self.fresh()
                self.lines.append(f"    const double {t} = {value};")
                value = t
            for t_ in tgt:
                self.assign_to(t_, value)
            return
        if isinstance(st, ast.AugAssign) and type(st.op) in _OPS:
            target = st.target
            cur = self.element(target) if isinstance(target, ast.Subscript) else self.expr(target)
            self.assign_to(target, f"({cur} {_OPS[type(st.op)]} {self.expr(st.value)})")
            return
        if (isinstance(st, ast.Expr) and isinstance(st.value, ast.Call) and isinstance(st.value.func, ast.Attribute)
                and st.value.func.attr == "fill" and isinstance(st.value.func.value, ast.Name)
                and self.alias.get(st.value.func.value.id, st.value.func.value.id) == "out"):
            size = math.prod(self.arrays["out"])
            if len(st.value.args) != 1:
                self.fail(st, "fill without one value")
            fill = self.expr(st.value.args[0])
            self.lines.append(f"    {{ int i; for (i = 0; i < {size}; i++) out[i] = {fill}; }}")
            return
        self.fail(st, f"the statement {ast.unparse(st).splitlines()[0]!r}")


def model_function_c(model, fname: str, cname: str) -> str:
    """C source of ``static void cname(const double *q, ..., double *out)``: the model's ``fname`` (regressor or
    inertia_regressor) translated from its ``_into`` source."""
    n, m = int(model.n), int(model.m)
    f = getattr(model, fname, None)
    if not inspect.isfunction(f):
        raise ExportError(f"model {model.name!r}: {fname} is not a plain function with source, so the C export cannot "
                          "translate it")
    try:
        src = into_source(f, fname)
    except (OSError, TypeError, SyntaxError):
        raise ExportError(f"model {model.name!r}: {fname} has no source to translate") from None
    fn = ast.parse(src).body[0]
    assert isinstance(fn, ast.FunctionDef)
    args = [a.arg for a in fn.args.args]
    if len(args) != len(SIGNATURES[fname]) + 1 or args[-1] != "_out":
        raise ExportError(f"model {model.name!r}: {fname} does not allocate and return its result array, so it cannot be "
                          "translated to C")
    arrays: dict[str, tuple[int, ...]] = {a: (n,) for a in args[:-1]}
    arrays["out"] = (n, m)
    tr = _Translator(model.name, fname, arrays)
    tr.alias["_out"] = "out"
    for st in fn.body:
        tr.statement(st)
    params = ", ".join(["double *ctx"] + [f"const double *{a}" for a in args[:-1]])
    unused = ["ctx"] + [a for a in args[:-1] if a not in tr.used]
    body = [f"    (void){a};" for a in unused] + tr.lines
    return "\n".join([f"/* {model.name}: {fname} (translated from {f.__module__}.{f.__name__}) */",
                      f"static void {cname}({params}, double *out) {{"] + body + ["}", ""])
