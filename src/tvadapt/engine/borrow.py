"""Borrowed arrays: the same memory with no owner attached, so that compiled code counts no references.

numba keeps an atomic reference count on every array it manages. Each view the kernel takes
(a design field out of the flat buffers, a row of a signal table, a piece of the work buffer)
increments that count when it is made and decrements it when it dies: two atomic instructions
on one cache line, some 20 cycles each, which numba's pruning pass removes only inside simple
blocks. The real-time step takes about a hundred such views per sample, and the loop's RK4
stages a dozen per substep; measured with ``perf`` before this module existed, the two atomic
instructions took about 40 % of the compiled step (docs/engine.md).

``borrowed(a)`` returns ``a`` with its owner (numba's *meminfo*) and its Python parent cleared,
so the views taken from it carry no owner either and their reference counting is a test of a
null pointer. It is safe only while something else keeps the memory alive for as long as the
borrowed array and its views are used: the kernel borrows its arguments (the caller holds them
for the call) and, in the loop, arrays it allocated itself and keeps referenced until the end
(:func:`keep_alive`). A borrowed array must never be returned or stored.

Run by Python, both are the identity: they change no arithmetic, so the compiled and the
uncompiled paths stay bitwise equal. :func:`register` teaches numba their compiled forms; it is
called by :mod:`tvadapt.engine.build` before it compiles anything.
"""

from __future__ import annotations


def borrowed(a):
    """``a`` without an owner in compiled code (no reference counting on it or its views); ``a`` in Python."""
    return a


def borrowed_fields(t):
    """A named tuple with each of its array fields :func:`borrowed` (scalars kept); ``t`` in Python."""
    return t


def matrix_view(v, rows, cols):
    """The C-contiguous vector ``v`` (of exactly ``rows * cols`` entries) seen as a (rows, cols) matrix: a view.

    ``v.reshape((rows, cols))``, which compiled calls a C helper (``numba_attempt_nocopy_reshape``, about
    25 ns) for what, on a contiguous vector, is two strides; compiled, this builds the view directly."""
    return v.reshape((rows, cols))


def keep_alive(a):
    """A use of ``a`` (nothing else): the owner of arrays borrowed from it lives at least until here."""
    return None


_registered = False


def register() -> None:
    """Register the compiled forms of :func:`borrowed`, :func:`borrowed_fields` and :func:`keep_alive` with numba."""
    global _registered
    if _registered:
        return
    from numba.core import cgutils, types
    from numba.extending import intrinsic, overload

    def _without_owner(context, builder, aryty, value):
        ary = context.make_array(aryty)(context, builder, value=value)
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        ary.parent = cgutils.get_null_value(ary.parent.type)
        return ary._getvalue()

    @intrinsic
    def _borrow(typingctx, a):
        if not isinstance(a, types.Array):
            return None

        def codegen(context, builder, sig, args):
            # the result is a new reference with no owner: numba's later decref of it is a no-op
            return _without_owner(context, builder, sig.args[0], args[0])
        return a(a), codegen

    @intrinsic
    def _borrow_fields(typingctx, t):
        if not isinstance(t, types.BaseTuple):
            return None

        def codegen(context, builder, sig, args):
            ty = sig.args[0]
            out = args[0]
            for i, fty in enumerate(ty.types):
                v = builder.extract_value(out, i)
                if isinstance(fty, types.Array):
                    v = _without_owner(context, builder, fty, v)
                else:
                    context.nrt.incref(builder, fty, v)  # returned as a new reference, like the arrays' (none)
                out = builder.insert_value(out, v, i)
            return out
        return t(t), codegen

    # plain overloads, not inline="always": inlined at numba's IR level, the tuple form lost the writes made
    # through its fields (tests/test_borrow.py); LLVM inlines these one-liners anyway
    @overload(borrowed)
    def _borrowed_impl(a):
        if isinstance(a, types.Array):
            return lambda a: _borrow(a)

    @overload(borrowed_fields)
    def _borrowed_fields_impl(t):
        if isinstance(t, types.BaseTuple):
            return lambda t: _borrow_fields(t)

    @intrinsic
    def _matrix(typingctx, v, rows, cols):
        if not (isinstance(v, types.Array) and v.ndim == 1 and v.layout == "C"):
            return None
        mat = types.Array(v.dtype, 2, "C")

        def codegen(context, builder, sig, args):
            from numba.np.arrayobj import populate_array
            vec = context.make_array(sig.args[0])(context, builder, value=args[0])
            r = context.cast(builder, args[1], sig.args[1], types.intp)
            c = context.cast(builder, args[2], sig.args[2], types.intp)
            out = context.make_array(mat)(context, builder)
            item = vec.itemsize
            populate_array(out, data=vec.data, shape=[r, c], strides=[builder.mul(c, item), item], itemsize=item,
                           meminfo=vec.meminfo)
            context.nrt.incref(builder, sig.args[0], args[0])  # the view shares v's owner (none when v is borrowed)
            return out._getvalue()
        return mat(v, rows, cols), codegen

    @overload(matrix_view)
    def _matrix_view_impl(v, rows, cols):
        if isinstance(v, types.Array) and v.ndim == 1 and v.layout == "C":
            def impl(v, rows, cols):
                if rows < 0 or cols < 0 or rows * cols != v.shape[0]:
                    raise ValueError("matrix_view: the vector has not rows * cols entries")
                return _matrix(v, rows, cols)
            return impl

    @overload(keep_alive)  # a real call (not inlined): the argument is used, so kept, until here
    def _keep_alive_impl(a):
        return lambda a: None

    _registered = True
