"""True parameters and disturbance *as the design model sees them*.

When the controller's design model is the plant's model, these are the plant's phi(t) and d(t).
The paper's experiment designs link 1 of the two-link arm on the single-link model (33): there
``I(t)`` is (34) and the disturbance in the form (33), ``I ddq1 + dI/dt dq1 = u1 + d``, is
(35) plus ``dI/dt dq1`` (docs/corrections.md), with ``u2 = tau2 - friction2 + d2`` and the external ``d1`` added.
"""

from __future__ import annotations

import numpy as np

from . import TwoLink
from ._two_link import link1_disturbance, link1_inertia, link1_inertia_rate


def reduced_link1(q, dq, tau, phi, d_ext, friction):
    """(I, d) of link 1's reduced model (33)-(36) at the two-link state; a plain function (the
    compiled loop logs it too). ``friction`` = [fv.., fc..] of the plant, ``d_ext`` its d(t)."""
    n = q.shape[0]
    sg = 1.0 if dq[1] > 0.0 else (-1.0 if dq[1] < 0.0 else 0.0)
    u2 = tau[1] - (friction[1] * dq[1] + friction[n + 1] * sg) + d_ext[1]
    inertia = link1_inertia(q, phi)
    d = link1_disturbance(q, dq, u2, phi) + link1_inertia_rate(q, dq, phi) * dq[0]
    return inertia, d + d_ext[0]


def view_mode(plant, design) -> int:
    """0: no view of the true design-model quantities, 1: the plant's own, 2: link 1 of the two-link arm."""
    if plant.model.name == design.model.name and design.joints.shape[0] == plant.n:
        return 1
    if isinstance(plant.model, TwoLink) and design.model.name == "single-link" and list(design.joints) == [0]:
        return 2
    return 0


def design_view(plant, design):
    """A function ``(t, q, dq, tau) -> (phi_true, d_true)`` for the design model, or None."""
    mode = view_mode(plant, design)
    if mode == 1:
        return lambda t, q, dq, tau: (plant.parameters(t), plant.disturbance(t))
    if mode == 2:
        def view(t, q, dq, tau):
            inertia, d = reduced_link1(np.asarray(q, float), np.asarray(dq, float), np.asarray(tau, float),
                                       plant.parameters(t), plant.disturbance(t), plant.friction)
            return np.array([inertia]), np.array([d])
        return view
    return None
