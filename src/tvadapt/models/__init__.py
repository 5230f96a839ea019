"""Built-in mechanical models; each follows the contract in :mod:`tvadapt.models.base`."""

from .base import MechanicalModel, friction_regressor, friction_torque
from .single_link import SingleLink
from .two_link import TwoLink

MODELS = {"single-link": SingleLink, "two-link": TwoLink}


def get_model(name: str) -> MechanicalModel:
    try:
        return MODELS[name]()
    except KeyError:
        raise ValueError(f"model must be one of {sorted(MODELS)}, got {name!r}") from None


__all__ = ["MechanicalModel", "SingleLink", "TwoLink", "MODELS", "get_model",
           "friction_regressor", "friction_torque"]
