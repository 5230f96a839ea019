"""Running a scenario: the loop drivers and what they return.

Modules: :mod:`._loop` (``simulate``: the sampled-data closed loop), :mod:`._step` (one controller sample run by
Python), :mod:`._realtime` (``make_controller``: the controller for your own loop), :mod:`._mujoco` (the loop
with MuJoCo integrating the plant), :mod:`._integrate` (RK4 in Python, a reference), :mod:`._result`
(the Result and its checksummed file), :mod:`._metrics`, :mod:`._warm` (``tvadapt compile``).
"""

from ._integrate import integrate_held
from ._iosys import controller_iosys, initial_state
from ._loop import simulate
from ._realtime import Controller, make_controller
from ._result import Result, load_result, open_result

__all__ = ["simulate", "make_controller", "Controller", "Result", "load_result", "open_result",
           "integrate_held", "controller_iosys", "initial_state"]  # the last three: a python-control loop (docs/export.md)
