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
    ``needs_own_gains``: its gains are not the shared table's (an older scenario does not carry them): the full check
    of a scenario builds it only when the scenario runs it or has its ``[controllers.NAME]`` table.
    ``colour``: its colour in every figure (None: one of a few spare colours, chosen by its name).
    ``paper_figures``: ``(kind, figure)`` pairs, the paper's figure that a figure of this kind redraws for it (the
    default titles: kind ``"states"`` or ``"torque"``).

    What ``tvadapt design`` makes for it follows from the same choices (docs/design.md): gains and projection sets
    where it adapts, the interval and boundary rule with ``intervals``, the orders with ``taylor_orders``, the robust
    term's bounds with ``robust``.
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
    needs_own_gains: bool = False
    colour: str | None = None
    paper_figures: tuple[tuple[str, str], ...] = ()

    def orders(self, g: Gains, parameter_names) -> tuple[list[int], int]:
        """p_j per parameter and r."""
        if self.taylor_orders:
            return [g.order.get(k, 1) for k in parameter_names], g.disturbance_order
        return [1] * len(parameter_names), self.disturbance_order

    def design_disturbance_order(self, chosen: int) -> int:
        """r as ``tvadapt design`` gives it: the recommendation's ``chosen`` r with ``taylor_orders``, else its own."""
        return chosen if self.taylor_orders else self.disturbance_order

    @property
    def has_robust_term(self) -> bool:
        """True if the family's law has the robust term rho sgn(s) of (10) (``robust`` is not ``"none"``)."""
        return self.robust != "none"
