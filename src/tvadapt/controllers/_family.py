"""What makes one named controller: every controller is law (10) with its own data (docs/method.md), and a
:class:`Family` says which data. :func:`tvadapt.controllers._build.build_design` reads it; each controller is one module
of this package holding its ``FAMILIES`` and listed once in :mod:`._registry`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..scenarios._schema import Gains


@dataclass(frozen=True)
class Family:
    """One named controller's choices, all read by :func:`~tvadapt.controllers._build.build_design`.

    ``adaptive``: its estimates adapt (Gamma > 0, projection sets from the gains); otherwise they are fixed at the
    nominal values (and friction at its true value unless ``friction = "none"``).
    ``taylor_orders``: the orders p_j and r come from ``order`` and ``disturbance_order`` of the gains (the Taylor
    law (4), (8)); otherwise p_j = 1 and r = ``disturbance_order``.
    ``intervals``: the estimates restart on intervals of length T with a boundary rule (``interval``, ``reset``).
    ``robust``: the robust term: ``"taylor"`` (the residue bounds (5), (7), (9) from c_p, c_r, or given),
    ``"worst-case"`` (the bounds of (22) on the parameter error, its rate and the disturbance, or given),
    ``"none"`` (never).
    ``rate_state``: the disturbance's l1 is a rate state without a projection set (docs/method.md (B4)).
    ``reexpand``: d_hat is re-expanded at every sample, no intervals ((B1)-(B3)).
    ``feedforward_desired``: the nominal feed-forward along the desired trajectory (pd-ff).
    ``shared_gains``: the shared ``[control.gains]`` table as this controller reads it, given its own override table.
    """

    name: str
    summary: str
    adaptive: bool
    taylor_orders: bool = False
    disturbance_order: int = 0
    intervals: bool = False
    robust: str = "none"
    rate_state: bool = False
    reexpand: bool = False
    feedforward_desired: bool = False
    shared_gains: Callable[[dict, dict], dict] | None = None

    def orders(self, g: Gains, parameter_names) -> tuple[list[int], int]:
        """p_j per parameter and r."""
        if self.taylor_orders:
            return [g.order.get(k, 1) for k in parameter_names], g.disturbance_order
        return [1] * len(parameter_names), self.disturbance_order
