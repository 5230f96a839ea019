"""Model functions as first-class arguments of the kernel: a C function address compiled, the function itself in Python.

The generic kernel (:mod:`tvadapt.engine._kernel`) is compiled once per installation, whatever the
model. It reaches a model's functions through a tuple of handles (:data:`MODEL_SLOTS`), and calls
each through :func:`call3`, :func:`call4` or :func:`call5`:

* run by Python, a handle is the model's ``_into`` function itself, and ``callK(f, a, ...)`` is
  ``f(a, ...)``;
* compiled, a handle is the address (an int64) of a (function, data) pair, two int64: the address of a
  C function ``void f(double *ctx, double *, ..., double *)`` that :mod:`tvadapt.engine._models` compiled
  (a numba ``cfunc`` over ``carray`` views) and the address of the model's data ``ctx``, passed as the
  function's first argument (a robot as data, :mod:`tvadapt.models._recursive`; unused, 0, by a model
  whose numbers are in its code). ``callK`` loads the pair and makes one indirect call with ``ctx`` and
  the arrays' data pointers. The kernel's type is
  therefore the same for every model (six int64), so numba compiles it once; the
  explicit C signature is what keeps numba from re-specialising on the function (numba issues
  6972 and 6251: a plain dispatcher passed as an argument is a new type per function). Compiled, the
  handles travel as one int64 array (numba unboxes an array faster than a tuple of six ints).

Only C-contiguous float64 arrays can be passed compiled (checked when the kernel is typed): every
array the kernel passes is a contiguous row, slice or :func:`tvadapt.engine._views.matrix_view`.
The callee knows the shapes (they are compiled into it), so the kernel checks the model's ``n`` and
``m`` against its arrays before the loop (:func:`tvadapt.engine._build.engine_for`).
"""

from __future__ import annotations

import ctypes

# the handles' order in the tuple the kernel receives (pm: the plant's model, dm: the design model)
# and, last, the law: the controller's flat step (kernel.law_flat), compiled on its own as a C function too
# and the plant's mass matrix, Coriolis matrix and gravity in one call (its RK4 stage: one indirect call, not three)
MODEL_SLOTS = ("pm_mass_matrix", "pm_coriolis_matrix", "pm_gravity", "dm_mass_matrix", "dm_regressor", "dm_inertia_regressor",
               "pm_plant_terms")
SLOTS = MODEL_SLOTS + ("law",)
PM_MASS, PM_CORIOLIS, PM_GRAVITY, DM_MASS, DM_REGRESSOR, DM_INERTIA, PM_TERMS, LAW = range(8)


def call3(f, a, b, out):
    """``f(a, b, out)``: a model function of two inputs writing into ``out``."""
    f(a, b, out)


def call4(f, a, b, c, out):
    """``f(a, b, c, out)``: a model function of three inputs writing into ``out``."""
    f(a, b, c, out)


def call5(f, a, b, c, d, out):
    """``f(a, b, c, d, out)``: a model function of four inputs writing into ``out``."""
    f(a, b, c, d, out)


def call6(f, a, b, c, out1, out2, out3):
    """``f(a, b, c, out1, out2, out3)``: a model function of three inputs writing into three outputs."""
    f(a, b, c, out1, out2, out3)


def call_law(f, F, I, S, C, t, q, dq, tau_out, fns, desired):
    """``f(F, I, S, C, t, q, dq, tau_out, fns, desired)``: the law's flat step (kernel.law_flat); its return code."""
    return f(F, I, S, C, t, q, dq, tau_out, fns, desired)


# The rare paths of the projection, compiled apart as C functions (engine._build, "apart") and called by the law through
# a slot: a cell of this process's memory whose address the law's code knows by a symbol before either is compiled, and
# which holds the C function's address once it is. So the law and they compile at the same time, in two processes.
# name -> argument kinds: "f1" float64 1-D, "i1" int64 1-D, "f2" float64 2-D (C-contiguous), "f" float64, "i" int64
APART = {
    "_metric_projection_outside": ("f1", "f1", "f1", "f1", "f", "f", "f1", "f2"),
    "_project_step_gathered": ("f1", "f1", "f1", "f1", "f1", "f1", "f1", "i1", "i", "f1", "f2"),
    "_clip_to_set_gathered": ("f1", "f1", "f1", "f1", "f1", "f1", "i1", "i", "f1", "f2"),
}
APART_CELLS = {name: ctypes.c_int64(0) for name in APART}


def apart_symbol(name: str) -> str:
    return f"tvadapt_apart{name}"


def register_apart() -> None:
    """Make each :data:`APART` function's slot symbol resolve to its cell, for code compiled or loaded in this process."""
    import llvmlite.binding as llvm
    for name, cell in APART_CELLS.items():
        llvm.add_symbol(apart_symbol(name), ctypes.addressof(cell))


def apart_signature(name: str):
    """numba's C signature of the :data:`APART` function ``name``: each array as its data pointer and its dimensions."""
    from numba.core import types
    f8, i8 = types.float64, types.int64
    args: list = []
    for kind in APART[name]:
        if kind in ("f1", "i1", "f2"):
            args += [types.CPointer(f8 if kind[0] == "f" else i8)] + [i8] * int(kind[1])
        else:
            args.append(f8 if kind == "f" else i8)
    return types.void(*args)


def _apart_stub(name):
    def stub(*args):
        raise TypeError(f"tvadapt.engine._fnptr: {name} through its slot runs compiled only")
    stub.__name__ = f"call{name}"
    return stub


# the functions the kernel calls in place of the APART ones: compiled, one indirect call through the slot
call_metric_projection_outside = _apart_stub("_metric_projection_outside")
call_project_step_gathered = _apart_stub("_project_step_gathered")
call_clip_to_set_gathered = _apart_stub("_clip_to_set_gathered")
APART_CALLS = {"_metric_projection_outside": call_metric_projection_outside, "_project_step_gathered": call_project_step_gathered,
               "_clip_to_set_gathered": call_clip_to_set_gathered}


# the C signature of the law's function: each array as (data pointer, length), ``desired`` as (pointer, rows, cols)
LAW_C_ARGS = ("F", "nF", "I", "nI", "S", "nS", "C", "nC", "t", "q", "nq", "dq", "ndq", "tau", "ntau", "fns", "nfns",
              "desired", "rows", "cols")


def law_signature():
    """numba's signature of the law's C function: ``int64 law(double *F, int64 nF, int64 *I, int64 nI, ...)``."""
    from numba.core import types
    d, i, n = types.CPointer(types.float64), types.CPointer(types.int64), types.int64
    return types.int64(d, n, i, n, d, n, i, n, types.float64, d, n, d, n, d, n, i, n, d, n, n)


_registered = False


def register() -> None:
    """Teach numba the compiled forms of :func:`call3`, :func:`call4` and :func:`call5` (an indirect call)."""
    global _registered
    if _registered:
        return
    from llvmlite import ir
    from numba.core import types
    from numba.extending import intrinsic, overload

    def _contiguous(x):
        return isinstance(x, types.Array) and x.dtype == types.float64 and x.layout == "C"

    def _typed(addr, arrays):
        if not isinstance(addr, types.Integer) or not all(_contiguous(a) for a in arrays):
            return None
        return types.void(addr, *arrays)

    def _codegen(context, builder, sig, args):
        """``h = (int64 *) addr; ((void (*)(double *ctx, double *, ...)) h[0])((double *) h[1], a.data, ...)``"""
        dp = ir.PointerType(ir.DoubleType())
        i64 = ir.IntType(64)
        pair = builder.inttoptr(args[0], i64.as_pointer())
        fn = builder.load(pair)
        ctx = builder.load(builder.gep(pair, [ir.Constant(i64, 1)]))
        ptrs = [builder.inttoptr(ctx, dp)] + [builder.bitcast(context.make_array(ty)(context, builder, value=v).data, dp)
                                              for ty, v in zip(sig.args[1:], args[1:], strict=True)]
        fnty = ir.FunctionType(ir.VoidType(), [dp] * len(ptrs))
        builder.call(builder.inttoptr(fn, fnty.as_pointer()), ptrs)
        return context.get_dummy_value()

    @intrinsic
    def icall3(typingctx, addr, a, b, out):
        sig = _typed(addr, (a, b, out))
        return None if sig is None else (sig, _codegen)

    @intrinsic
    def icall4(typingctx, addr, a, b, c, out):
        sig = _typed(addr, (a, b, c, out))
        return None if sig is None else (sig, _codegen)

    @intrinsic
    def icall5(typingctx, addr, a, b, c, d, out):
        sig = _typed(addr, (a, b, c, d, out))
        return None if sig is None else (sig, _codegen)

    @intrinsic
    def icall6(typingctx, addr, a, b, c, out1, out2, out3):
        sig = _typed(addr, (a, b, c, out1, out2, out3))
        return None if sig is None else (sig, _codegen)

    def _reject(arrays):
        bad = [a for a in arrays if not _contiguous(a)]
        if bad:
            raise TypeError(f"tvadapt.engine._fnptr: a model function takes C-contiguous float64 arrays, got {bad[0]}")

    def _lawcodegen(context, builder, sig, args):
        """``((int64 (*)(...)) addr)(F.data, len(F), ..., desired.data, rows, cols)``"""
        i64 = ir.IntType(64)
        vals, tys = [], []
        for ty, v in zip(sig.args[1:], args[1:], strict=True):
            if isinstance(ty, types.Array):
                ary = context.make_array(ty)(context, builder, value=v)
                elem = context.get_data_type(ty.dtype)
                vals.append(builder.bitcast(ary.data, ir.PointerType(elem)))
                tys.append(ir.PointerType(elem))
                for k in range(ty.ndim):
                    vals.append(builder.extract_value(ary.shape, k))
                    tys.append(i64)
            else:
                vals.append(context.cast(builder, v, ty, types.float64))
                tys.append(ir.DoubleType())
        fnty = ir.FunctionType(i64, tys)
        return builder.call(builder.inttoptr(args[0], fnty.as_pointer()), vals)

    def _law_array(x, dtype, ndim):
        return isinstance(x, types.Array) and x.dtype == dtype and x.ndim == ndim and x.layout == "C"

    @intrinsic
    def icall_law(typingctx, addr, F, I, S, C, t, q, dq, tau, fns, desired):
        f8, i8 = types.float64, types.int64
        ok = (isinstance(addr, types.Integer) and _law_array(F, f8, 1) and _law_array(I, i8, 1) and _law_array(S, f8, 1)
              and _law_array(C, i8, 1) and isinstance(t, (types.Float, types.Integer)) and _law_array(q, f8, 1)
              and _law_array(dq, f8, 1) and _law_array(tau, f8, 1) and _law_array(fns, i8, 1) and _law_array(desired, f8, 2))
        if not ok:
            return None
        return types.int64(addr, F, I, S, C, t, q, dq, tau, fns, desired), _lawcodegen

    @overload(call_law)
    def _call_law(f, F, I, S, C, t, q, dq, tau_out, fns, desired):
        if isinstance(f, types.Integer):
            return lambda f, F, I, S, C, t, q, dq, tau_out, fns, desired: icall_law(f, F, I, S, C, t, q, dq, tau_out, fns,
                                                                                   desired)

    def _apart_typed(name, args):
        want = {"f1": (types.float64, 1), "i1": (types.int64, 1), "f2": (types.float64, 2)}
        ok = len(args) == len(APART[name])
        for kind, a in zip(APART[name], args, strict=False):
            if kind in want:
                ok = ok and _law_array(a, *want[kind])
            else:
                ok = ok and isinstance(a, (types.Float, types.Integer)) and not isinstance(a, types.Boolean)
        return types.void(*args) if ok else None

    def _apart_codegen(name):
        symbol = apart_symbol(name)

        def codegen(context, builder, sig, args):
            """``((void (*)(...)) *slot)(a.data, a.shape..., x, ...)``, ``slot`` the external symbol of ``name``."""
            i64 = ir.IntType(64)
            vals, tys = [], []
            for ty, v in zip(sig.args, args, strict=True):
                if isinstance(ty, types.Array):
                    ary = context.make_array(ty)(context, builder, value=v)
                    elem = ir.PointerType(context.get_data_type(ty.dtype))
                    vals.append(builder.bitcast(ary.data, elem))
                    tys.append(elem)
                    for k in range(ty.ndim):
                        vals.append(builder.extract_value(ary.shape, k))
                        tys.append(i64)
                elif isinstance(ty, types.Float):
                    vals.append(context.cast(builder, v, ty, types.float64))
                    tys.append(ir.DoubleType())
                else:
                    vals.append(context.cast(builder, v, ty, types.int64))
                    tys.append(i64)
            slot = builder.module.globals.get(symbol)
            if slot is None:
                slot = ir.GlobalVariable(builder.module, i64, name=symbol)  # a declaration: the cell is defined elsewhere
            fnty = ir.FunctionType(ir.VoidType(), tys)
            builder.call(builder.inttoptr(builder.load(slot), fnty.as_pointer()), vals)
            return context.get_dummy_value()
        return codegen

    M, P, Q = "_metric_projection_outside", "_project_step_gathered", "_clip_to_set_gathered"

    @intrinsic
    def icall_metric(typingctx, z, gamma, centre, half_width, eps, q, out, W):
        sig = _apart_typed(M, (z, gamma, centre, half_width, eps, q, out, W))
        return None if sig is None else (sig, _apart_codegen(M))

    @intrinsic
    def icall_project(typingctx, theta, step, gamma, centre, half_width, eps, q, group, n_groups, out, W):
        sig = _apart_typed(P, (theta, step, gamma, centre, half_width, eps, q, group, n_groups, out, W))
        return None if sig is None else (sig, _apart_codegen(P))

    @intrinsic
    def icall_clip(typingctx, theta, gamma, centre, half_width, eps, q, group, n_groups, out, W):
        sig = _apart_typed(Q, (theta, gamma, centre, half_width, eps, q, group, n_groups, out, W))
        return None if sig is None else (sig, _apart_codegen(Q))

    @overload(call_metric_projection_outside)
    def _call_metric(z, gamma, centre, half_width, eps, q, out, W):
        return lambda z, gamma, centre, half_width, eps, q, out, W: icall_metric(z, gamma, centre, half_width, eps, q, out, W)

    @overload(call_project_step_gathered)
    def _call_project(theta, step, gamma, centre, half_width, eps, q, group, n_groups, out, W):
        return (lambda theta, step, gamma, centre, half_width, eps, q, group, n_groups, out, W:
                icall_project(theta, step, gamma, centre, half_width, eps, q, group, n_groups, out, W))

    @overload(call_clip_to_set_gathered)
    def _call_clip(theta, gamma, centre, half_width, eps, q, group, n_groups, out, W):
        return (lambda theta, gamma, centre, half_width, eps, q, group, n_groups, out, W:
                icall_clip(theta, gamma, centre, half_width, eps, q, group, n_groups, out, W))

    @overload(call3)
    def _call3(f, a, b, out):
        if isinstance(f, types.Integer):
            _reject((a, b, out))
            return lambda f, a, b, out: icall3(f, a, b, out)

    @overload(call4)
    def _call4(f, a, b, c, out):
        if isinstance(f, types.Integer):
            _reject((a, b, c, out))
            return lambda f, a, b, c, out: icall4(f, a, b, c, out)

    @overload(call6)
    def _call6(f, a, b, c, out1, out2, out3):
        if isinstance(f, types.Integer):
            _reject((a, b, c, out1, out2, out3))
            return lambda f, a, b, c, out1, out2, out3: icall6(f, a, b, c, out1, out2, out3)

    @overload(call5)
    def _call5(f, a, b, c, d, out):
        if isinstance(f, types.Integer):
            _reject((a, b, c, d, out))
            return lambda f, a, b, c, d, out: icall5(f, a, b, c, d, out)

    _registered = True
