import dataclasses

import numpy as np
import pytest

import tvadapt


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


HAND_MADE = ("paper-single-link", "paper-two-link-ideal", "paper-two-link", "filling-arm")


def fixture_scenario(name):
    """A built-in scenario by name, the paper scenarios and the filling arm with the hand-made gains they carried
    before their designs (tvadapt.experiments.study.hand_made): a fixed fixture for tests of the law's and the loop's
    mechanics, whose tolerances and recorded results were set on those gains, whatever gains the built-ins carry."""
    if name in HAND_MADE:
        from tvadapt.experiments.study import hand_made
        return hand_made(name)
    return tvadapt.scenario(name)


def hand_made_path(name) -> str:
    """The path of the hand-made file of a built-in scenario (:func:`fixture_scenario`), for what takes a file."""
    from importlib import resources
    return str(resources.files("tvadapt.scenarios").joinpath("builtin", "hand-made", f"{name}.toml"))


def shortened(name_or_sc, duration=0.5, settle=0.1, **loop):
    """A built-in scenario (:func:`fixture_scenario`) cut short, for fast tests."""
    sc = fixture_scenario(name_or_sc) if isinstance(name_or_sc, str) else name_or_sc
    return dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=duration, settle_time=settle, **loop))


@pytest.fixture(scope="session", autouse=True)
def compiled_kernel():
    """tvadapt's kernel and the built-in models compiled (or loaded from the cache) once, before the first test, so
    that the tests, and the processes they start, find them compiled (tvadapt.simulation._warm; about 30 s into an empty cache)."""
    from tvadapt.engine._build import numba_available
    if numba_available():
        from tvadapt.simulation._warm import warm
        warm()
