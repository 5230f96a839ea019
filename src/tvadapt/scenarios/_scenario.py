"""The scenario: one run's plant, loop and controllers (the file's top level, docs/scenarios.md), and its simulated plant."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

from ._plant import Plant as SimulatedPlant
from ._schema import Control, GainsOverride, Loop, Plant, limits

DEFAULT_CONTROLLER = "taylor-adaptive"  # the paper's law (10), (15)-(17): what a scenario runs unless it names another


@dataclass(frozen=True)
class Scenario:
    name: str = "custom"
    description: str = ""
    seed: int = field(default=0, metadata=limits(0, 2**63 - 1))
    controller: str = DEFAULT_CONTROLLER
    plant_spec: Plant = field(default_factory=Plant, metadata={"key": "plant"})
    loop: Loop = field(default_factory=Loop)
    control: Control = field(default_factory=Control)
    controllers: dict[str, GainsOverride] = field(default_factory=dict)  # [controllers.NAME]: overrides of [control.gains]

    @functools.cached_property
    def plant(self):
        """The simulated plant (a model with its true phi(t), d(t)); ``[plant]`` in the file."""
        return SimulatedPlant.from_spec(self.plant_spec)
