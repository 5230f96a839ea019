"""A safe expression language for time signals in scenario files: ``"3 + 1.5*sin(4*pi*t)"``.

Scenario files are shared between people, so reading one must never run code. An expression is
parsed with :func:`ast.parse` (mode ``"eval"``: this builds a syntax tree only, no code object is
made and nothing is executed) and the tree is then rebuilt, node by node, against an allow-list;
anything else is refused with a one-line :class:`ScenarioError`. ``eval``, ``exec`` and SymPy's
string parser are never used.

Grammar (docs/reliability.md)::

    expr   := number | "t" | "pi" | "e" | expr ("+" | "-" | "*" | "/") expr | ("-" | "+") expr
            | expr "**" constant | func "(" expr ")" | "(" expr ")"
    func   := sin | cos | exp | tanh | sqrt | log

The exponent of ``**`` must fold to a constant with ``|exponent| <= MAX_EXPONENT``; a non-integer
exponent needs a base > 0 over the run, a negative one a base != 0. The functions are the
analytic ones, so every derivative the controller needs (c_p = sup |f^(p)|, eq. (4)) exists
wherever the expression is defined; ``abs``, ``sign``, ``min``/``max`` and the like are left out
on purpose (they have no derivative at their kinks, so c_p would not exist). ``sqrt``, ``log`` and
``/`` need their argument > 0 (!= 0 for ``/``) over the whole run: this is proved with interval
arithmetic when the scenario is validated (:meth:`Expression.check_domain`).

What an :class:`Expression` gives:

* its exact derivatives of any order, by symbolic differentiation of the tree (with trivial
  simplification: constant folding, ``0*x``, ``1*x``, ``x+0``, ...);
* vectorised NumPy evaluation (:meth:`Expression.values`), used by ``SineBank.values`` and so by
  the compiled loop's tables;
* a rigorous upper bound of ``sup_{t in [0, H]} |f^(p)(t)|`` (:meth:`Expression.derivative_bound`)
  by interval arithmetic with bisection (branch and bound), to a stated relative tolerance;
* a flat postfix program (two arrays) and :func:`run_program`, a plain loop over float64 and
  int64 arrays that ``numba.njit`` compiles unchanged, so an expression can go into compiled code.
"""

from __future__ import annotations

import ast
import functools
import math
import numbers

import numpy as np

from .._errors import ScenarioError

MAX_TEXT = 1000  # characters
MAX_NODES = 400  # syntax-tree nodes
MAX_DEPTH = 40  # nesting depth of the tree (and of parentheses)
MAX_EXPONENT = 8  # |b| in a ** b
MAX_ORDER = 8  # highest derivative order offered
MAX_DERIVATIVE_NODES = 200_000  # a derivative tree larger than this is refused (never hit by sensible input)

FUNCTIONS = ("sin", "cos", "exp", "tanh", "sqrt", "log")
CONSTANTS = {"pi": math.pi, "e": math.e}
ALLOWED = "numbers, t, pi, e, + - * / and ** with a constant exponent, unary -, and sin cos exp tanh sqrt log of one argument"

# Nodes are tuples: ("c", value), ("t",), (op, a, b) for op in + - * /, ("neg", a),
# ("pow", a, exponent), (func, a) for func in FUNCTIONS.


class _Refused(Exception):
    pass


# ---------------------------------------------------------------------------------------
# parsing: the syntax tree against the allow-list
# ---------------------------------------------------------------------------------------

def parse(text, where: str = "expression"):
    """The tree of ``text``, or a ScenarioError naming ``where`` and what was refused."""
    try:
        return _parse(text)
    except _Refused as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def _parse(text):
    if not isinstance(text, str):
        raise _Refused(f"an expression must be a string, got {type(text).__name__}")
    if len(text) > MAX_TEXT:
        raise _Refused(f"expression too long ({len(text)} characters, at most {MAX_TEXT})")
    if not text.strip():
        raise _Refused("empty expression")
    depth = 0
    for ch in text:  # before ast.parse: deep nesting must not reach the parser's recursion
        depth += ch in "([{"
        depth -= ch in ")]}"
        if depth > MAX_DEPTH:
            raise _Refused(f"expression nested too deeply (more than {MAX_DEPTH} levels)")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise _Refused(f"not a valid expression ({exc.msg}); allowed: {ALLOWED}") from None
    except (ValueError, RecursionError, MemoryError):
        raise _Refused(f"not a valid expression; allowed: {ALLOWED}") from None
    count = sum(1 for _ in ast.walk(tree))
    if count > MAX_NODES:
        raise _Refused(f"expression too large ({count} syntax nodes, at most {MAX_NODES})")
    return _build(tree.body, 1)


def _build(node, depth):
    if depth > MAX_DEPTH:
        raise _Refused(f"expression nested too deeply (more than {MAX_DEPTH} levels)")
    if isinstance(node, ast.Constant):
        v = node.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise _Refused(f"constant {v!r} is not allowed (numbers only)")
        try:
            v = float(v)
        except OverflowError:
            raise _Refused("number too large") from None
        if not math.isfinite(v):
            raise _Refused("numbers must be finite")
        return ("c", v)
    if isinstance(node, ast.Name):
        if node.id == "t":
            return ("t",)
        if node.id in CONSTANTS:
            return ("c", CONSTANTS[node.id])
        raise _Refused(f"unknown name {node.id!r}; allowed: t, pi, e and the functions {', '.join(FUNCTIONS)}")
    if isinstance(node, ast.UnaryOp):
        a = _build(node.operand, depth + 1)
        if isinstance(node.op, ast.USub):
            return neg(a)
        if isinstance(node.op, ast.UAdd):
            return a
        raise _Refused(f"operator {type(node.op).__name__} is not allowed; allowed: {ALLOWED}")
    if isinstance(node, ast.BinOp):
        ops = {ast.Add: add, ast.Sub: sub, ast.Mult: mul, ast.Div: div}
        if isinstance(node.op, ast.Pow):
            b = _build(node.right, depth + 1)
            if b[0] != "c":
                raise _Refused("the exponent of ** must be a constant")
            if not abs(b[1]) <= MAX_EXPONENT:
                raise _Refused(f"exponent {b[1]:g} too large (|exponent| <= {MAX_EXPONENT})")
            return power(_build(node.left, depth + 1), b[1])
        f = ops.get(type(node.op))
        if f is None:
            raise _Refused(f"operator {type(node.op).__name__} is not allowed; allowed: {ALLOWED}")
        return f(_build(node.left, depth + 1), _build(node.right, depth + 1))
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise _Refused(f"only calls of {', '.join(FUNCTIONS)} by name are allowed")
        if node.func.id not in FUNCTIONS:
            raise _Refused(f"function {node.func.id!r} is not allowed; allowed: {', '.join(FUNCTIONS)}")
        if len(node.args) != 1 or node.keywords or isinstance(node.args[0], ast.Starred):
            raise _Refused(f"{node.func.id}() takes exactly one argument")
        return func(node.func.id, _build(node.args[0], depth + 1))
    what = {ast.Attribute: "attribute access", ast.Subscript: "subscripts", ast.Lambda: "lambda",
            ast.ListComp: "comprehensions", ast.GeneratorExp: "comprehensions", ast.SetComp: "comprehensions",
            ast.DictComp: "comprehensions", ast.Compare: "comparisons", ast.BoolOp: "and/or",
            ast.IfExp: "if-else", ast.NamedExpr: ":=", ast.JoinedStr: "strings"}.get(type(node), type(node).__name__)
    raise _Refused(f"{what} not allowed; allowed: {ALLOWED}")


# ---------------------------------------------------------------------------------------
# constructors with trivial simplification
# ---------------------------------------------------------------------------------------

ZERO, ONE = ("c", 0.0), ("c", 1.0)


def _const(v: float):
    if not math.isfinite(v):
        raise _Refused("a constant part of the expression overflows")
    return ("c", v)


def _is(a, v) -> bool:
    return a[0] == "c" and a[1] == v


def add(a, b):
    if a[0] == "c" and b[0] == "c":
        return _const(a[1] + b[1])
    if _is(a, 0.0):
        return b
    if _is(b, 0.0):
        return a
    return ("+", a, b)


def sub(a, b):
    if a[0] == "c" and b[0] == "c":
        return _const(a[1] - b[1])
    if _is(b, 0.0):
        return a
    if _is(a, 0.0):
        return neg(b)
    return ("-", a, b)


def mul(a, b):
    if a[0] == "c" and b[0] == "c":
        return _const(a[1] * b[1])
    if _is(a, 0.0) or _is(b, 0.0):
        return ZERO
    if _is(a, 1.0):
        return b
    if _is(b, 1.0):
        return a
    if _is(a, -1.0):
        return neg(b)
    if _is(b, -1.0):
        return neg(a)
    return ("*", a, b)


def div(a, b):
    if b[0] == "c":
        if b[1] == 0.0:
            raise _Refused("division by zero")
        return mul(a, _const(1.0 / b[1])) if a[0] != "c" else _const(a[1] / b[1])
    if _is(a, 0.0):
        return ZERO
    return ("/", a, b)


def neg(a):
    if a[0] == "c":
        return ("c", -a[1])
    if a[0] == "neg":
        return a[1]
    return ("neg", a)


def power(a, n: float):
    if n == 0.0:
        return ONE
    if n == 1.0:
        return a
    if a[0] == "c":
        if a[1] <= 0.0 and not float(n).is_integer():
            raise _Refused("a non-integer power of a constant <= 0")
        if a[1] == 0.0 and n < 0:
            raise _Refused("division by zero")
        try:
            return _const(a[1] ** n)
        except OverflowError:
            raise _Refused("a constant part of the expression overflows") from None
    return ("pow", a, float(n))


def func(name: str, a):
    if a[0] == "c":
        x = a[1]
        if name in ("sqrt", "log") and x <= 0:
            raise _Refused(f"{name}({x:g}) is not defined")
        try:
            return _const(float(getattr(math, name)(x)))
        except OverflowError:
            raise _Refused("a constant part of the expression overflows") from None
    return (name, a)


# ---------------------------------------------------------------------------------------
# symbolic derivative d/dt
# ---------------------------------------------------------------------------------------

def differentiate(node):
    k = node[0]
    if k == "c":
        return ZERO
    if k == "t":
        return ONE
    if k in ("+", "-"):
        return (add if k == "+" else sub)(differentiate(node[1]), differentiate(node[2]))
    if k == "*":
        a, b = node[1], node[2]
        return add(mul(differentiate(a), b), mul(a, differentiate(b)))
    if k == "/":
        a, b = node[1], node[2]
        return div(sub(mul(differentiate(a), b), mul(a, differentiate(b))), power(b, 2.0))
    if k == "neg":
        return neg(differentiate(node[1]))
    a = node[1]
    da = differentiate(a)
    if _is(da, 0.0):
        return ZERO
    if k == "pow":
        n = node[2]
        return mul(mul(("c", n), power(a, n - 1.0)), da)
    if k == "sin":
        return mul(func("cos", a), da)
    if k == "cos":
        return neg(mul(func("sin", a), da))
    if k == "exp":
        return mul(node, da)
    if k == "tanh":
        return mul(sub(ONE, power(node, 2.0)), da)
    if k == "sqrt":
        return div(da, mul(("c", 2.0), node))
    if k == "log":
        return div(da, a)
    raise AssertionError(k)  # pragma: no cover


def size(node) -> int:
    if node[0] in ("c", "t"):
        return 1
    if node[0] == "pow":
        return 1 + size(node[1])
    return 1 + sum(size(x) for x in node[1:])


def to_text(node) -> str:
    """The tree back as an expression string (fully parenthesised; parses to the same tree)."""
    k = node[0]
    if k == "c":
        return repr(node[1]) if node[1] >= 0 else f"({node[1]!r})"
    if k == "t":
        return "t"
    if k in ("+", "-", "*", "/"):
        return f"({to_text(node[1])} {k} {to_text(node[2])})"
    if k == "neg":
        return f"(-{to_text(node[1])})"
    if k == "pow":
        return f"({to_text(node[1])} ** {node[2]!r})"
    return f"{k}({to_text(node[1])})"


# ---------------------------------------------------------------------------------------
# point evaluation (NumPy, vectorised)
# ---------------------------------------------------------------------------------------

_NP = {"sin": np.sin, "cos": np.cos, "exp": np.exp, "tanh": np.tanh, "sqrt": np.sqrt, "log": np.log}


def evaluate(node, t):
    """The value at ``t`` (a float or an array of times), with NumPy."""
    k = node[0]
    if k == "c":
        return np.full(np.shape(t), node[1]) if np.ndim(t) else node[1]
    if k == "t":
        return np.asarray(t, float) if np.ndim(t) else float(t)
    if k == "+":
        return evaluate(node[1], t) + evaluate(node[2], t)
    if k == "-":
        return evaluate(node[1], t) - evaluate(node[2], t)
    if k == "*":
        return evaluate(node[1], t) * evaluate(node[2], t)
    if k == "/":
        return evaluate(node[1], t) / evaluate(node[2], t)
    if k == "neg":
        return -evaluate(node[1], t)
    if k == "pow":
        n = node[2]
        a = evaluate(node[1], t)
        return a ** int(n) if n.is_integer() and n > 0 else np.power(a, n)
    return _NP[k](evaluate(node[1], t))


# ---------------------------------------------------------------------------------------
# interval arithmetic (rigorous enclosures of a tree over boxes of t, vectorised)
# ---------------------------------------------------------------------------------------

class _Domain(Exception):
    """Some box has an argument outside a function's domain (mask in ``args[0]``)."""


def _out(lo, hi):
    """Round outwards by 4 ulps: IEEE + - * / are within 0.5 ulp, libm's sin, exp, ... within 1-2."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    return lo - 4 * np.spacing(np.abs(lo)), hi + 4 * np.spacing(np.abs(hi))


def _trig_range(a, b, peak, trough, f):
    """Range of sin (peak pi/2, trough -pi/2) or cos (0, pi) over [a, b], element-wise."""
    fa, fb = f(a), f(b)
    lo, hi = np.minimum(fa, fb), np.maximum(fa, fb)
    two_pi = 2 * math.pi
    slack = 1e-9 * (1.0 + np.abs(a) + np.abs(b))  # include an extremum that rounding puts just outside
    kp = np.ceil((a - peak) / two_pi - 1e-9)
    hi = np.where(peak + two_pi * kp <= b + slack, 1.0, hi)
    kt = np.ceil((a - trough) / two_pi - 1e-9)
    lo = np.where(trough + two_pi * kt <= b + slack, -1.0, lo)
    wide = (b - a) >= two_pi
    return _out(np.where(wide, -1.0, lo), np.where(wide, 1.0, hi))


def enclose(node, lo, hi):
    """(lower, upper) arrays enclosing the tree's values over each box [lo_i, hi_i] of t."""
    k = node[0]
    if k == "c":
        return np.full(lo.shape, node[1]), np.full(lo.shape, node[1])
    if k == "t":
        return lo, hi
    if k in ("+", "-", "*", "/"):
        a0, a1 = enclose(node[1], lo, hi)
        b0, b1 = enclose(node[2], lo, hi)
        if k == "+":
            return _out(a0 + b0, a1 + b1)
        if k == "-":
            return _out(a0 - b1, a1 - b0)
        if k == "/":
            bad = (b0 <= 0) & (b1 >= 0)
            if bad.any():
                raise _Domain(bad, "a denominator", "!= 0")
            b0, b1 = 1.0 / b1, 1.0 / b0
            b0, b1 = _out(b0, b1)
        p = np.stack([a0 * b0, a0 * b1, a1 * b0, a1 * b1])
        return _out(p.min(axis=0), p.max(axis=0))
    a0, a1 = enclose(node[1], lo, hi)
    if k == "neg":
        return -a1, -a0
    if k == "pow":
        n = node[2]
        if not n.is_integer():
            bad = a0 <= 0
            if bad.any():
                raise _Domain(bad, f"the base of ** {n:g}", "> 0")
            p0, p1 = a0**n, a1**n
            return _out(np.minimum(p0, p1), np.maximum(p0, p1))
        if n < 0:
            bad = (a0 <= 0) & (a1 >= 0)
            if bad.any():
                raise _Domain(bad, f"the base of ** {n:g}", "!= 0")
        p0, p1 = a0**n, a1**n
        lo_, hi_ = np.minimum(p0, p1), np.maximum(p0, p1)
        if int(n) % 2 == 0 and n > 0:
            lo_ = np.where((a0 <= 0) & (a1 >= 0), 0.0, lo_)
        return _out(lo_, hi_)
    if k == "sin":
        return _trig_range(a0, a1, math.pi / 2, -math.pi / 2, np.sin)
    if k == "cos":
        return _trig_range(a0, a1, 0.0, math.pi, np.cos)
    if k in ("sqrt", "log"):
        bad = a0 <= 0  # > 0 also for sqrt: its derivatives divide by it
        if bad.any():
            raise _Domain(bad, f"the argument of {k}", "> 0")
    with np.errstate(over="ignore"):
        return _out(_NP[k](a0), _NP[k](a1))  # exp, tanh, sqrt, log are increasing


# ---------------------------------------------------------------------------------------
# sup |f| over [0, H] by branch and bound
# ---------------------------------------------------------------------------------------

RTOL = 1e-6  # the bound is within RTOL (relative) of the true sup, or ATOL absolute
ATOL = 1e-12
MAX_BOXES = 400_000  # total boxes examined; past this the (still rigorous) bound is returned as is


def sup_abs(node, horizon: float, rtol: float = RTOL, atol: float = ATOL, where: str = "expression") -> float:
    """A guaranteed upper bound U of ``sup_{t in [0, horizon]} |node(t)|``.

    The interval enclosure of every box that may hold the sup is bisected until
    ``U <= (1 + rtol) L + atol``, with L the largest |f| actually seen at a sample point (so the
    bound is within that tolerance of the true sup). Boxes whose enclosure cannot exceed the
    target are dropped, and the largest enclosure among them is kept in U, so U stays rigorous.
    """
    if node[0] == "c":
        return abs(node[1])
    H = float(horizon)
    grid = np.linspace(0.0, H, 257)
    with np.errstate(all="ignore"):
        L = float(np.nanmax(np.abs(evaluate(node, grid))))
    lo, hi = grid[:-1], grid[1:]
    dropped = 0.0
    seen = 0
    while True:
        seen += lo.shape[0]
        try:
            e0, e1 = enclose(node, lo, hi)
        except _Domain as exc:
            raise ScenarioError(f"{where}: {exc.args[1]} must be {exc.args[2]} over the run (near t = "
                                f"{lo[exc.args[0]][0]:.6g} s); it is not, or it cannot be proved") from None
        up = np.maximum(np.abs(e0), np.abs(e1))
        if not np.all(np.isfinite(up)):
            raise ScenarioError(f"{where}: not bounded over the run (overflow near t = {lo[~np.isfinite(up)][0]:.6g} s)")
        target = (1.0 + rtol) * L + atol
        keep = up > target
        if (~keep).any():
            dropped = max(dropped, float(up[~keep].max()))
        if not keep.any():
            return dropped
        if seen > MAX_BOXES or np.all((hi - lo)[keep] <= 4 * np.spacing(np.abs(hi[keep]) + 1.0)):
            return max(dropped, float(up[keep].max()))
        lo, hi = lo[keep], hi[keep]
        mid = 0.5 * (lo + hi)
        with np.errstate(all="ignore"):
            fm = np.abs(evaluate(node, mid))
        L = max(L, float(np.nanmax(fm)))
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])


def check_domain(node, horizon: float, where: str) -> None:
    """Prove (interval arithmetic with bisection) that sqrt, log, / and ** are defined on [0, H]."""
    H = float(horizon)
    lo, hi = np.linspace(0.0, H, 65)[:-1], np.linspace(0.0, H, 65)[1:]
    for _ in range(40):
        try:
            enclose(node, lo, hi)
            return
        except _Domain as exc:
            bad, what, allowed = exc.args
            with np.errstate(all="ignore"):
                vals = evaluate(node, np.concatenate([lo[bad], hi[bad]]))
            if not np.all(np.isfinite(vals)):
                tt = np.concatenate([lo[bad], hi[bad]])[~np.isfinite(vals)][0]
                raise ScenarioError(f"{where}: {what} must be {allowed} over the run; it is not at t = {tt:.6g} s") from None
            mid = 0.5 * (lo[bad] + hi[bad])
            lo = np.concatenate([lo[bad], mid])
            hi = np.concatenate([mid, hi[bad]])
            if lo.shape[0] > 200_000:
                break
    raise ScenarioError(f"{where}: {what} must be {allowed} over the run; it cannot be proved near t = {lo[0]:.6g} s")


# ---------------------------------------------------------------------------------------
# the flat postfix program and its numba-compilable evaluator
# ---------------------------------------------------------------------------------------

OPCODES = {"c": 0, "t": 1, "+": 2, "-": 3, "*": 4, "/": 5, "neg": 6, "pow": 7,
           "sin": 8, "cos": 9, "exp": 10, "tanh": 11, "sqrt": 12, "log": 13}


def program(node):
    """(ops int64, args float64, stack size): the tree in postfix order."""
    ops, args = [], []
    depth = [0, 0]

    def emit(op, arg, change):
        ops.append(OPCODES[op])
        args.append(arg)
        depth[0] += change
        depth[1] = max(depth[1], depth[0])

    def walk(nd):
        k = nd[0]
        if k == "c":
            emit("c", nd[1], 1)
        elif k == "t":
            emit("t", 0.0, 1)
        elif k in ("+", "-", "*", "/"):
            walk(nd[1])
            walk(nd[2])
            emit(k, 0.0, -1)
        elif k == "pow":
            walk(nd[1])
            emit("pow", nd[2], 0)
        else:
            walk(nd[1])
            emit(k, 0.0, 0)

    walk(node)
    return np.asarray(ops, np.int64), np.asarray(args, np.float64), max(depth[1], 1)


def run_program(ops, args, t, stack):
    """Evaluate a postfix program at time ``t``; ``stack`` is a float64 work array (plain loop, numba njit-able)."""
    sp = 0
    for i in range(ops.shape[0]):
        op = ops[i]
        if op == 0:
            stack[sp] = args[i]
            sp += 1
        elif op == 1:
            stack[sp] = t
            sp += 1
        elif op <= 5:
            b = stack[sp - 1]
            a = stack[sp - 2]
            sp -= 1
            if op == 2:
                stack[sp - 1] = a + b
            elif op == 3:
                stack[sp - 1] = a - b
            elif op == 4:
                stack[sp - 1] = a * b
            else:
                stack[sp - 1] = a / b
        else:
            a = stack[sp - 1]
            if op == 6:
                r = -a
            elif op == 7:
                r = a ** args[i]
            elif op == 8:
                r = math.sin(a)
            elif op == 9:
                r = math.cos(a)
            elif op == 10:
                r = math.exp(a)
            elif op == 11:
                r = math.tanh(a)
            elif op == 12:
                r = math.sqrt(a)
            else:
                r = math.log(a)
            stack[sp - 1] = r
    return stack[0]


def run_program_many(ops, args, times, out, stack):
    """``run_program`` at every time of ``times`` into ``out`` (numba njit-able)."""
    for k in range(times.shape[0]):
        out[k] = run_program(ops, args, times[k], stack)
    return out


def jit_evaluators(jit):
    """(run_program, run_program_many) compiled with ``jit`` (e.g. ``numba.njit``); the plain
    functions above are the source, unchanged."""
    run = jit(run_program)

    def many(ops, args, times, out, stack):
        for k in range(times.shape[0]):
            out[k] = run(ops, args, times[k], stack)
        return out

    return run, jit(many)


# ---------------------------------------------------------------------------------------
# the signal object
# ---------------------------------------------------------------------------------------

class Expression:
    """A parsed expression signal f(t) with its derivatives, bounds and compiled programs."""

    def __init__(self, text: str, where: str = "expression"):
        self.text = text
        self.where = where
        self.tree = parse(text, where)
        self._der = [self.tree]

    def tree_of(self, order: int):
        """The tree of f^(order) (order 0 = f), built on demand and cached."""
        if isinstance(order, (bool, float)) or not isinstance(order, numbers.Integral) or not 0 <= order <= MAX_ORDER:
            raise ScenarioError(f"{self.where}: derivative order must be an integer in 0..{MAX_ORDER}, got {order!r}")
        order = int(order)
        while len(self._der) <= order:
            d = differentiate(self._der[-1])
            if size(d) > MAX_DERIVATIVE_NODES:
                raise ScenarioError(f"{self.where}: derivative of order {len(self._der)} too large to handle")
            self._der.append(d)
        return self._der[order]

    def value(self, t: float) -> float:
        return self.derivative(t, 0)

    def derivative(self, t: float, order: int) -> float:
        with np.errstate(all="ignore"):
            return float(evaluate(self.tree_of(order), float(t)))

    def values(self, times, order: int = 0) -> np.ndarray:
        times = np.asarray(times, float)
        with np.errstate(all="ignore"):
            return np.asarray(evaluate(self.tree_of(order), times), float) * np.ones(times.shape)

    def derivative_bound(self, order: int, horizon: float) -> float:
        """Guaranteed upper bound of sup_{[0, horizon]} |f^(order)|, within RTOL of it."""
        return sup_abs(self.tree_of(order), horizon, where=self.where)

    def shifted_bound(self, offset: float, horizon: float) -> float:
        """Guaranteed upper bound of sup_{[0, horizon]} |offset + f|."""
        return sup_abs(add(("c", float(offset)), self.tree), horizon, where=self.where)

    def check_domain(self, horizon: float, orders: int = 2) -> None:
        """f and its first ``orders`` derivatives are defined (finite) on [0, horizon]."""
        check_domain(self.tree, horizon, self.where)

    def program(self, order: int = 0):
        return program(self.tree_of(order))


@functools.lru_cache(maxsize=256)
def compile_expression(text: str, where: str = "expression") -> Expression:
    return Expression(text, where)
