"""A controller as a python-control system: ``Controller.to_iosys()`` (docs/export.md).

A discrete-time :class:`control.NonlinearIOSystem` with ``dt = Ts``: inputs the measured positions and velocities of
every plant joint (``q[i]``, then ``dq[i]``), outputs the torques of every plant joint (``tau[i]``), state the
controller's state (the estimates, then the interval's sample count and its start ``t0``). Its update and output
functions are tvadapt's own step (:func:`tvadapt.simulation._step.step`, pure: python-control may call either as
often as it likes), so a loop closed with :func:`control.interconnect` computes what ``tvadapt.simulate`` computes.
"""

from __future__ import annotations

import numpy as np

__all__ = ["controller_iosys", "initial_state"]


def controller_iosys(design, name: str = "ctrl"):
    """The discrete-time python-control system of ``design`` (a :class:`tvadapt.controllers._design.Design`)."""
    try:
        import control as ct
    except ImportError:
        raise ImportError("Controller.to_iosys needs python-control: pip install 'tvadapt[control]'") from None
    from ..controllers._design import ControllerState, sent_length
    from ._step import step

    n = int(design.open_loop.shape[0])
    N = int(design.n_theta)

    def advance(t, x, u):
        st = ControllerState(np.array(x[:N], dtype=float), int(round(float(x[N]))), float(x[N + 1]),
                             np.array(x[N + 2:], dtype=float))
        u = np.asarray(u, dtype=float)
        tau, new, _ = step(design, st, float(t), u[:n].copy(), u[n:].copy())
        return tau, np.concatenate([new.theta, [float(new.count), new.t0], new.sent])

    # with prediction = "model" the commands in flight are state too (docs/method.md (L4))
    states = [f"theta[{s}]" for s in design.theta_names] + ["count", "t0"] + [f"sent[{i}]" for i in range(sent_length(design))]
    return ct.nlsys(lambda t, x, u, params: advance(t, x, u)[1], lambda t, x, u, params: advance(t, x, u)[0], dt=design.Ts,
                    inputs=[f"q[{i}]" for i in range(n)] + [f"dq[{i}]" for i in range(n)],
                    outputs=[f"tau[{i}]" for i in range(n)], states=states, name=name)


def initial_state(design) -> np.ndarray:
    """The system's initial state: the initial estimates, count 0, t0 = 0."""
    from ..controllers._design import sent_length
    return np.concatenate([np.asarray(design.theta0, float), [0.0, 0.0], np.zeros(sent_length(design))])
