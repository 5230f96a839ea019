"""Built-in mechanical models; each follows the contract in :mod:`tvadapt.models._base`.

``MODELS`` maps a name to a factory (a class, or a function) returning the model. Models derived
from a Lagrangian (:mod:`tvadapt.models.symbolic`) are added with :func:`register_model`; a factory may
be lazy (the ``filling-arm`` model is derived, or loaded from the on-disk cache, on first use).
"""

from __future__ import annotations

from ._base import MechanicalModel, friction_regressor, friction_torque
from ._registry import MODELS, get_model, register_model
from ._single_link import SingleLink
from ._two_link import TwoLink


def _filling_arm() -> MechanicalModel:
    from .symbolic._robots import filling_arm
    return filling_arm()


register_model("filling-arm", _filling_arm)


def _panda() -> MechanicalModel:
    from ._urdf_chain import panda_with_payload  # the URDF from example-robot-data (the 'urdf' extra)
    return panda_with_payload()


register_model("panda", _panda)

from .symbolic import Link, Payload, lagrangian_model, planar_chain  # noqa: E402 - after the registry is filled

# models from a URDF, imported on first use (an import of tvadapt.models stays as quick as the built-in ones need):
# name -> (module, its name there)
_FROM_URDF = {"chain_model": ("._urdf_chain", "chain_model"),      # the recursive regressor (docs/models.md)
              "ChainModel": ("._urdf_chain", "ChainModel"),
              "URDFPayload": ("._urdf_chain", "Payload"),           # a grasped body on a URDF chain's link
              "example_robot_path": ("._urdf_chain", "example_robot_path"),  # a URDF of example-robot-data (the 'urdf' extra)
              "load_urdf": ("._urdf", "load"),                      # through Pinocchio (the 'urdf' extra; docs/mujoco.md)
              "URDFModel": ("._urdf", "URDFModel")}


def __getattr__(name: str):
    if name in _FROM_URDF:
        import importlib
        module, attr = _FROM_URDF[name]
        value = getattr(importlib.import_module(module, __name__), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_FROM_URDF))  # the lazy names too (dir(), tab completion, the API reference)


__all__ = ["MechanicalModel", "SingleLink", "TwoLink", "MODELS", "get_model", "register_model",
           "friction_regressor", "friction_torque",
           "lagrangian_model", "planar_chain", "Link", "Payload", *_FROM_URDF]
