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


@pytest.fixture(scope="session", autouse=True)
def compiled_kernel():
    """tvadapt's kernel and the built-in models compiled (or loaded from the cache) once, before the first test, so
    that the tests, and the processes they start, find them compiled (tvadapt.simulation._warm; about 30 s into an empty cache)."""
    from tvadapt.engine._build import numba_available
    if numba_available():
        from tvadapt.simulation._warm import warm
        warm()
