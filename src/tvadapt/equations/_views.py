"""Views of C-contiguous arrays by offset and length: slices the compiled kernel takes without their normalisation.

Run by Python each is the slice it names. Compiled (``tvadapt.engine._views.register`` lowers them), each is a pointer,
a shape and strides, without what numba spends on every slice (negative bounds, clamping to the array, the step:
some 25 instructions): the law takes about two hundred views a sample. Compiled code has no bounds checks, so the
caller keeps every view inside its array, as the kernel's carving of its work buffers does.
"""


def vector_view(v, start, length):
    """``v[start:start + length]`` of a C-contiguous vector (the caller keeps it inside ``v``): a view.

    Compiled, a pointer and a length, without the slice's normalisation (negative bounds, clamping, the step),
    about 25 instructions that numba spends on every slice: the law carves some two hundred views a sample."""
    return v[start:start + length]


def row_view(M, row, length):
    """``M[row, :length]`` of a C-contiguous matrix (the caller keeps ``row`` and ``length`` inside it): a view,
    compiled as :func:`vector_view`."""
    return M[row, :length]


def rows_view(M, first, count):
    """``M[first:first + count]`` of a C-contiguous matrix (the caller keeps the rows inside it): a view of whole rows,
    compiled as :func:`vector_view`."""
    return M[first:first + count]
