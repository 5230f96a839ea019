"""Built-in mechanical models; each follows the contract in :mod:`tvadapt.models.base`.

``MODELS`` maps a name to a factory (a class, or a function) returning the model. Models derived
from a Lagrangian (:mod:`tvadapt.models.symbolic`) are added with :func:`register_model`; a factory may
be lazy (the ``filling-arm`` model is derived, or loaded from the on-disk cache, on first use).
"""

from __future__ import annotations

from .base import MechanicalModel, friction_regressor, friction_torque
from .registry import MODELS, get_model, register_model
from .single_link import SingleLink
from .two_link import TwoLink


def _filling_arm() -> MechanicalModel:
    from .symbolic.robots import filling_arm
    return filling_arm()


register_model("filling-arm", _filling_arm)


def _panda() -> MechanicalModel:
    from .urdf_chain import panda_with_payload  # the URDF from example-robot-data (the 'urdf' extra)
    return panda_with_payload()


register_model("panda", _panda)

from .symbolic import Link, Payload, lagrangian_model, planar_chain  # noqa: E402 - after the registry is filled

__all__ = ["MechanicalModel", "SingleLink", "TwoLink", "MODELS", "get_model", "register_model",
           "friction_regressor", "friction_torque",
           "lagrangian_model", "planar_chain", "Link", "Payload"]
