"""Running a scenario: the loop drivers and what they return.

Modules: :mod:`.loop` (``simulate``: the sampled-data closed loop), :mod:`.step` (one controller sample run by
Python), :mod:`.realtime` (``make_controller``: the controller for your own loop), :mod:`.mujoco` (the loop
with MuJoCo integrating the plant), :mod:`.integrate` (RK4 in Python, a reference), :mod:`.result`
(the Result and its checksummed file), :mod:`.metrics`, :mod:`.warm` (``tvadapt compile``).
"""

from .loop import simulate
from .realtime import Controller, make_controller
from .result import Result, load_result, open_result

__all__ = ["simulate", "make_controller", "Controller", "Result", "load_result", "open_result"]
