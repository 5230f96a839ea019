import dataclasses

import numpy as np
import pytest

import tvadapt


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def shortened(name_or_sc, duration=0.5, settle=0.1, **loop):
    """A built-in scenario cut short, for fast tests."""
    sc = tvadapt.scenario(name_or_sc) if isinstance(name_or_sc, str) else name_or_sc
    return dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=duration, settle_time=settle, **loop))
