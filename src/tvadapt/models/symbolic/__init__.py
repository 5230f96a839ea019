"""Models from a Lagrangian: derive M, C, g, F, phi, Y1, Y2 symbolically, generate, cache, register::

    import sympy as sp
    from tvadapt.models.symbolic import lagrangian_model
    q, dq, m, I = sp.symbols("q dq m I")
    model = lagrangian_model("pendulum", q=[q], dq=[dq], T=I * dq**2 / 2, V=-m * 9.81 * 0.3 * sp.cos(q),
                             parameters=[I, m])

The result is a :class:`tvadapt.models.MechanicalModel` whose functions live in a generated
Python module in the on-disk cache (:mod:`._codegen`), registered so that
``tvadapt.models.get_model(name)`` and scenarios (``[plant] model = "pendulum"``) find it. A
second build with the same input imports the cached module and does no derivation (and, for a
:func:`planar_chain`, does not even import SymPy). SymPy is the ``symbolic`` extra.
"""

from ._chain import Link, Payload, planar_chain
from ._error import SymbolicError
from ._lagrangian import cached_model, lagrangian_model

__all__ = ["lagrangian_model", "planar_chain", "Link", "Payload", "SymbolicError", "cached_model"]
