"""True parameters and disturbance *as the design model sees them*.

When the controller's design model is the plant's model, these are the plant's phi(t) and d(t).
The paper's experiment designs link 1 of the two-link arm on the single-link model (33): there
``I(t)`` is (34) and the disturbance in the form (33), ``I ddq1 + dI/dt dq1 = u1 + d``, is
(35) plus ``dI/dt dq1`` (docs/corrections.md), with ``u2 = tau2 - friction2 + d2`` and the external ``d1`` added.
"""

from __future__ import annotations

import numpy as np

from .models import TwoLink


def design_view(plant, design):
    """A function ``(t, q, dq, tau) -> (phi_true, d_true)`` for the design model, or None."""
    same = plant.model.name == design.model.name and design.joints.shape[0] == plant.n
    if same:
        return lambda t, q, dq, tau: (plant.parameters(t), plant.disturbance(t))
    if isinstance(plant.model, TwoLink) and design.model.name == "single-link" and list(design.joints) == [0]:
        n = plant.n

        def view(t, q, dq, tau):
            phi = plant.parameters(t)
            d_ext = plant.disturbance(t)
            u2 = tau[1] - (plant.friction[1] * dq[1] + plant.friction[n + 1] * np.sign(dq[1])) + d_ext[1]
            inertia = TwoLink.link1_inertia(q, phi)
            d = TwoLink.link1_disturbance(q, dq, u2, phi) + TwoLink.link1_inertia_rate(q, dq, phi) * dq[0]
            return np.array([inertia]), np.array([d + d_ext[0]])

        return view
    return None
