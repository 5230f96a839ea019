"""Controller.to_iosys(): the controller as a python-control system, closed around the two-link arm with
control.interconnect, gives tvadapt's own run bit for bit.

The plant is python-control's discrete-time system whose update is the RK4 substeps over one period under the held
torque (tvadapt.simulation._integrate, as benchmarks/bench_loop.py's baseline), then the actuator's saturation;
the controller is to_iosys() unchanged. Equal to the last bit because the two loops do the same operations: the same
step, the same RK4 stage by stage (the test would show a reordered sum).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import tvadapt

ct = pytest.importorskip("control", reason="python-control (the control extra) is not installed")


def test_the_two_link_closed_loop_in_python_control_is_tvadapts_run():
    from tvadapt.simulation._integrate import integrate_held
    from tvadapt.simulation._iosys import initial_state
    sc = tvadapt.scenario("paper-two-link-ideal")
    sc = dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=0.4, settle_time=0.1))
    ref = tvadapt.simulate(sc)
    ctl = tvadapt.make_controller(sc)
    C = ctl.to_iosys()
    assert C.dt == ctl.Ts and C.ninputs == 4 and C.noutputs == 2 and C.nstates == ctl.design.n_theta + 2
    plant, L = sc.plant, sc.loop
    n, nsub, Ts = plant.n, int(round(L.Ts / L.substep)), L.Ts
    lim = np.asarray(L.torque_limit, float)

    def update(t, x, u, params):
        q, dq = integrate_held(plant, t, x[:n], x[n:], np.clip(u, -lim, lim), Ts, nsub)
        return np.concatenate([q, dq])

    P = ct.nlsys(update, lambda t, x, u, params: x, dt=Ts, inputs=[f"tau[{i}]" for i in range(n)],
                 outputs=[f"q[{i}]" for i in range(n)] + [f"dq[{i}]" for i in range(n)], states=2 * n, name="plant")
    loop = ct.interconnect([P, C], inplist=[], outlist=["plant.q[0]", "plant.q[1]", "ctrl.tau[0]", "ctrl.tau[1]"], dt=Ts)
    T = np.arange(ref.t.shape[0]) * Ts
    X0 = np.concatenate([plant.q0, plant.dq0, initial_state(ctl.design)])
    out = ct.input_output_response(loop, T, 0, X0=X0)
    np.testing.assert_array_equal(out.outputs[:2].T, ref.q)
    np.testing.assert_array_equal(out.outputs[2:].T, ref.tau_cmd)
    np.testing.assert_array_equal(out.states[2 * n:2 * n + ctl.design.n_theta].T, ref.theta)


def test_the_docs_example_runs():
    """docs/export.md's python-control loop, as written (it asserts its own equality with tvadapt's run)."""
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "docs" / "export.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1
    exec(compile(blocks[0], "docs/export.md", "exec"), {})
