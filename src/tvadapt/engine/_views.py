"""Array views for a kernel compiled without numba's runtime: a vector seen as a matrix, a C pointer seen as an array.

The kernel (:mod:`tvadapt.engine._build`) is compiled with ``_nrt=False``: it allocates nothing (its
callers pass every buffer) and so needs no reference counts. With the runtime, numba counts references
on every array and on every view taken of it, and its counting functions are never inlined
(``NRT_incref``/``NRT_decref`` are ``noinline``): the loop made several hundred such calls per sample.
Without the runtime, numba refuses any compiled function that returns an array other than one of its
arguments, so the two views the kernel needs beyond slicing are lowered directly, with no compiled
implementation function of their own:

* :func:`matrix_view`: a C-contiguous vector as a (rows, cols) matrix (``reshape`` compiled calls a C helper,
  ``numba_attempt_nocopy_reshape``, about 25 ns, for what is two strides);
* :func:`pointer_array`: numba's ``carray`` (the law's C function receives its arrays as pointers).

Run by Python, :func:`matrix_view` is ``reshape``; :func:`pointer_array` and :func:`local_copy` (a model's C
function's own copy of ``q``, so that LLVM may merge its sines and cosines) are compiled only. Compiled code
has no bounds checks: callers pass exactly ``rows * cols`` entries (the kernel carves them with ``_take``).
:func:`register` teaches numba their compiled forms; :mod:`tvadapt.engine._build` calls it before it
compiles anything.
"""

from __future__ import annotations

from ..equations._views import row_view, rows_view, vector_view

__all__ = ["local_copy", "matrix_view", "pointer_array", "register", "row_view", "rows_view", "vector_view"]


def matrix_view(v, rows, cols):
    """The C-contiguous vector ``v`` (of exactly ``rows * cols`` entries) seen as a (rows, cols) matrix: a view."""
    return v.reshape((rows, cols))


def pointer_array(ptr, shape):
    """The C array at ``ptr`` of ``shape`` (a tuple of one or two ints) as a C-contiguous array with no owner:
    numba's ``carray`` for code compiled without the runtime (compiled only)."""
    raise TypeError("tvadapt.engine._views.pointer_array runs compiled only")


def local_copy(ptr, n):
    """The ``n`` doubles at ``ptr`` copied into the compiled function's own stack frame, as an array (compiled only).

    A model's C function reads ``q`` through this copy so that LLVM knows the outputs it writes (M, C, g, through
    other pointers) cannot change it: ``cos(q[1])`` in M and ``sin(q[1])`` in C are then of one loaded value, and
    LLVM computes them as one ``sincos``. The copy lives as long as the function that makes it (an ``alloca`` in
    its entry block): never return it."""
    raise TypeError("tvadapt.engine._views.local_copy runs compiled only")


_registered = False


def register() -> None:
    """Register the compiled forms of :func:`matrix_view` and :func:`pointer_array` with numba."""
    global _registered
    if _registered:
        return
    import llvmlite.ir as ir
    from numba.core import cgutils, types
    from numba.core.imputils import lower_builtin
    from numba.extending import type_callable
    from numba.np.arrayobj import populate_array

    def typed_view(fn, ndim_in: int, ndim_out: int) -> None:
        """``fn(a, i, j)`` typed: a C-contiguous array of ``ndim_in`` dimensions and two integers give a C-contiguous
        array of ``ndim_out`` dimensions of its dtype (a view: each lowering below shares ``a``'s memory)."""
        @type_callable(fn)
        def _type(context):
            def typer(a, i, j):
                if (isinstance(a, types.Array) and a.ndim == ndim_in and a.layout == "C" and isinstance(i, types.Integer)
                        and isinstance(j, types.Integer)):
                    return types.Array(a.dtype, ndim_out, "C")
            return typer

    typed_view(matrix_view, 1, 2)
    typed_view(vector_view, 1, 1)
    typed_view(row_view, 2, 1)
    typed_view(rows_view, 2, 2)

    def _operands(context, builder, sig, args):
        """The array argument as numba's struct and the two integers as intp."""
        a = context.make_array(sig.args[0])(context, builder, value=args[0])
        return (a, context.cast(builder, args[1], sig.args[1], types.intp), context.cast(builder, args[2], sig.args[2], types.intp))

    def _view(context, builder, sig, args, base, offset, shape, strides):
        """A C-contiguous view of ``shape`` at ``offset`` items into ``base``'s data, sharing its owner (the runtime's
        reference, compiled with it as the tests do)."""
        out = context.make_array(sig.return_type)(context, builder)
        populate_array(out, data=builder.gep(base.data, [offset]), shape=shape, strides=strides, itemsize=base.itemsize,
                       meminfo=base.meminfo)
        if context.enable_nrt:
            context.nrt.incref(builder, sig.args[0], args[0])
        return out._getvalue()

    @lower_builtin(matrix_view, types.Array, types.Integer, types.Integer)
    def _matrix_view_lower(context, builder, sig, args):
        vec, r, c = _operands(context, builder, sig, args)
        zero = context.get_constant(types.intp, 0)
        return _view(context, builder, sig, args, vec, zero, [r, c], [builder.mul(c, vec.itemsize), vec.itemsize])

    @lower_builtin(vector_view, types.Array, types.Integer, types.Integer)
    def _vector_view_lower(context, builder, sig, args):
        vec, start, length = _operands(context, builder, sig, args)
        return _view(context, builder, sig, args, vec, start, [length], [vec.itemsize])

    @lower_builtin(row_view, types.Array, types.Integer, types.Integer)
    def _row_view_lower(context, builder, sig, args):
        mat, row, length = _operands(context, builder, sig, args)
        cols = builder.extract_value(mat.shape, 1)
        return _view(context, builder, sig, args, mat, builder.mul(row, cols), [length], [mat.itemsize])

    @lower_builtin(rows_view, types.Array, types.Integer, types.Integer)
    def _rows_view_lower(context, builder, sig, args):
        mat, first, count = _operands(context, builder, sig, args)
        cols = builder.extract_value(mat.shape, 1)
        return _view(context, builder, sig, args, mat, builder.mul(first, cols), [count, cols],
                     [builder.mul(cols, mat.itemsize), mat.itemsize])

    @type_callable(pointer_array)
    def _pointer_array_type(context):
        def typer(ptr, shape):
            if (isinstance(ptr, types.CPointer) and isinstance(shape, types.UniTuple) and shape.count in (1, 2)
                    and isinstance(shape.dtype, types.Integer)):
                return types.Array(ptr.dtype, shape.count, "C")
        return typer

    @lower_builtin(pointer_array, types.CPointer, types.UniTuple)
    def _pointer_array_lower(context, builder, sig, args):
        aryty = sig.return_type
        out = context.make_array(aryty)(context, builder)
        item = context.get_constant(types.intp, context.get_abi_sizeof(context.get_data_type(aryty.dtype)))
        shape = [context.cast(builder, builder.extract_value(args[1], k), sig.args[1].dtype, types.intp)
                 for k in range(aryty.ndim)]
        strides = [builder.mul(shape[1], item), item] if aryty.ndim == 2 else [item]
        populate_array(out, data=builder.bitcast(args[0], out.data.type), shape=shape, strides=strides, itemsize=item,
                       meminfo=None)
        return out._getvalue()

    @type_callable(local_copy)
    def _local_copy_type(context):
        def typer(ptr, n):
            if isinstance(ptr, types.CPointer) and isinstance(n, types.IntegerLiteral):
                return types.Array(ptr.dtype, 1, "C")
        return typer

    @lower_builtin(local_copy, types.CPointer, types.IntegerLiteral)
    def _local_copy_lower(context, builder, sig, args):
        aryty = sig.return_type
        n = sig.args[1].literal_value
        elem = context.get_data_type(aryty.dtype)
        buf = cgutils.alloca_once(builder, ir.ArrayType(elem, n), name="local_copy")
        data = builder.bitcast(buf, elem.as_pointer())
        src = builder.bitcast(args[0], elem.as_pointer())
        for k in range(n):
            idx = context.get_constant(types.intp, k)
            builder.store(builder.load(builder.gep(src, [idx])), builder.gep(data, [idx]))
        out = context.make_array(aryty)(context, builder)
        item = context.get_constant(types.intp, context.get_abi_sizeof(elem))
        populate_array(out, data=builder.bitcast(data, out.data.type), shape=[context.get_constant(types.intp, n)],
                       strides=[item], itemsize=item, meminfo=None)
        return out._getvalue()

    _registered = True
