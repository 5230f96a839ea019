"""tvadapt.simulation._mujoco: the same closed loop with MuJoCo integrating the plant."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

import tvadapt
from tvadapt._errors import ScenarioError
from tvadapt.scenarios._io import with_settings
from tvadapt.scenarios._schema import Signal
from tvadapt.simulation._result import open_result

mujoco = pytest.importorskip("mujoco")
from tvadapt.assets import asset_path  # noqa: E402
from tvadapt.simulation._mujoco import MujocoPlant, load_mjcf  # noqa: E402

MJ = {"plant.simulator": "mujoco", "plant.mjcf": "two-link"}


def test_paper_two_link_closed_loop_peaks_agree_on_both_plants():
    """Issue 3: link-1 error peaks within 10% (built-in RK4 at 0.5 ms substeps vs MuJoCo RK4 at 0.5 ms).

    6 s with the peak taken after 2 s keeps the test short; the full 20 s run is in docs/mujoco.md.
    """
    sc = with_settings(tvadapt.scenario("paper-two-link-ideal"), {"loop.duration": 6.0, "loop.settle_time": 2.0})
    rb = tvadapt.simulate(sc)
    rm = tvadapt.simulate(with_settings(sc, MJ))
    assert rm.extra["simulator"] == "mujoco" and rm.extra["mujoco_integrator"] == "RK4"
    assert rm.extra["mujoco_timestep"] == pytest.approx(sc.loop.substep)
    pb, pm = rb.metrics()["peak_error_settled"][0], rm.metrics()["peak_error_settled"][0]
    assert abs(pm - pb) <= 0.1 * pb
    assert pb < 1e-3  # the loop really tracks (7.5e-5 rad on the full run)
    # link 2 spins up the same way under 4 N m (friction: MuJoCo's frictionloss against sgn)
    assert np.abs(rb.dq[:, 1] - rm.dq[:, 1]).max() < 0.01 * np.abs(rb.dq[:, 1]).max()


def test_disturbance_is_applied_with_the_sign_of_1():
    sc = with_settings(tvadapt.scenario("paper-two-link-ideal"), {"loop.duration": 1.0, "loop.settle_time": 0.0})
    dist = {"plant.disturbance": [{"offset": 30.0, "amplitude": [20.0], "frequency": [2.0]}, {"offset": -3.0}]}
    base_b, base_m = tvadapt.simulate(sc, "pd-ff"), tvadapt.simulate(with_settings(sc, MJ), "pd-ff")
    dis_b = tvadapt.simulate(with_settings(sc, dist), "pd-ff")
    dis_m = tvadapt.simulate(with_settings(sc, {**MJ, **dist}), "pd-ff")
    effect = np.abs(dis_b.q - base_b.q).max()
    assert effect > 1e-3
    assert np.abs(dis_m.q - dis_b.q).max() < 0.02 * effect
    assert np.abs(base_m.q - base_b.q).max() < 0.02 * effect


def test_mj_setConst_is_needed_after_writing_body_mass():
    """Holding the arm upright under torques below the Coulomb friction for 1 s: a model whose
    payload mass was written at run time plus mj_setConst moves exactly as one compiled with that
    mass; without mj_setConst the frictionloss regularisation (dof_invweight0) is the old mass's
    and the wrist creeps twice as far (0.030 rad against 0.014 rad, measured)."""
    xml = asset_path("filling-arm", "mjcf").read_text()
    heavy = xml.replace('mass="1.0" diaginertia="0.001 0.001 0.001"', 'mass="3.0" diaginertia="0.003 0.003 0.003"')
    assert heavy != xml

    def hold(model, write, setconst):
        if write:
            b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "payload")
            model.body_mass[b] = 3.0
            model.body_inertia[b] = 0.003
            if setconst:
                mujoco.mj_setConst(model, mujoco.MjData(model))
        d = mujoco.MjData(model)
        d.qpos[:] = [np.pi / 2, 0.0, 0.0]  # links up: no gravity torque
        d.qfrc_applied[:] = [0.5, 0.3, 0.05]  # below frictionloss 0.8, 0.5, 0.1
        for _ in range(2000):
            mujoco.mj_step(model, d)
        return d.qpos.copy()

    compiled = hold(mujoco.MjModel.from_xml_string(heavy), False, False)
    updated = hold(mujoco.MjModel.from_xml_string(xml), True, True)
    stale = hold(mujoco.MjModel.from_xml_string(xml), True, False)
    assert np.abs(updated - compiled).max() < 1e-12
    assert np.abs(stale - compiled).max() > 1e-3


def test_F_term_is_M_of_the_mass_rate_times_dq():
    """The F dq of (1) applied by the MuJoCo plant (body Jacobians) against Pinocchio's M(q, dphi) dq."""
    pytest.importorskip("pinocchio")
    from tvadapt.models._urdf import load

    urdf = load("filling-arm", {"payload": "m_p"})
    sig = Signal(offset=1.5, amplitude=(1.0,), frequency=(0.4,))
    # the [plant] table's fields the MuJoCo plant reads (plant.physical is tvadapt.models.symbolic's field)
    spec = SimpleNamespace(model="filling-arm", mjcf="filling-arm", viscous=(), coulomb=(), physical={"m_p": sig},
                           mujoco_bodies={"payload": "m_p"})
    mj = MujocoPlant(spec, 3, 0.0005)
    rng = np.random.default_rng(0)
    from tvadapt.scenarios._signals import SineBank
    bank = SineBank([sig])
    for t in rng.uniform(0, 3, 20):
        q, dq = rng.uniform(-np.pi, np.pi, 3), rng.normal(0, 2, 3)
        mj.reset(q, dq)
        mj.set_masses(bank.value(t))
        rate = bank.derivative(t, 1)
        expect = urdf.mass_matrix(q, urdf.parameter_rates_of(rate)) @ dq
        assert np.abs(mj.parameter_force(bank.derivative(t, 1)) - expect).max() < 1e-9
        assert mj.model.body_mass[-1] == pytest.approx(bank.value(t)[0])


def test_mujoco_result_files_and_metrics(tmp_path):
    sc = with_settings(tvadapt.scenario("paper-two-link"), {**MJ, "loop.duration": 0.2, "loop.settle_time": 0.0})
    r = tvadapt.simulate(sc)
    assert r.status == "ok" and r.complete
    m = r.metrics()
    json.dumps(m, allow_nan=False)
    r.to_netcdf(tmp_path / "r.nc")
    assert open_result(tmp_path / "r.nc").sizes["time"] == r.t.shape[0]
    # the torque MuJoCo applied: within the actuators' forcerange, equal to the command when not saturated
    assert np.all(np.abs(r.tau) <= np.array([240.0, 40.0]) + 1e-9)
    ok = np.all(np.abs(r.tau_cmd) < [240.0, 40.0], axis=1)
    assert np.abs(r.tau[ok] - r.tau_cmd[ok]).max() < 1e-9


def test_actuator_forcerange_limits_the_applied_torque():
    sc = with_settings(tvadapt.scenario("paper-two-link-ideal"), {**MJ, "loop.duration": 0.05, "loop.torque_limit": [1000.0, 1000.0],
                                                                 "control.open_loop_torque": [0.0, 100.0]})
    r = tvadapt.simulate(sc)
    assert np.allclose(r.tau_cmd[:, 1], 100.0) and np.allclose(r.tau[:, 1], 40.0)  # motor2 forcerange 40 N m


def test_bad_mujoco_settings_are_one_line_errors():
    base = tvadapt.scenario("paper-two-link-ideal")
    with pytest.raises(ScenarioError, match="plant.simulator"):
        with_settings(base, {"plant.simulator": "bullet"})
    with pytest.raises(ScenarioError, match="plant.mjcf"):
        with_settings(base, {"plant.simulator": "mujoco"})
    with pytest.raises(ScenarioError, match="plant.mujoco_bodies.payload"):
        with_settings(base, {**MJ, "plant.mujoco_bodies": {"payload": "m_p"}})
    with pytest.raises(ScenarioError, match="plant.mjcf"):
        tvadapt.simulate(with_settings(base, {**MJ, "plant.mjcf": "no-such-robot"}))
    with pytest.raises(ScenarioError, match="nq = 3"):
        tvadapt.simulate(with_settings(base, {**MJ, "plant.mjcf": "filling-arm"}))
    with pytest.raises(ScenarioError, match="plant.mjcf"):
        load_mjcf(__file__)  # not MJCF
    with pytest.raises(ScenarioError, match="loop.spike_size"):
        tvadapt.simulate(with_settings(base, {**MJ, "loop.spike_probability": 0.1}))


def test_filling_arm_with_a_ramping_payload_matches_the_builtin_plant(monkeypatch):
    """The symbolic filling-arm model on tvadapt's RK4 against the MJCF on MuJoCo's, the payload
    filling from 0.3 to 2.8 kg in 1 s under pd-ff: the joints agree to 1e-4 rad (measured 4e-6,
    4e-6, 4e-5). Without the F term of (1) they differ by 5e-3 to 4e-2 rad: MuJoCo alone does not
    integrate plant (1) when a mass changes."""
    pytest.importorskip("sympy")
    from pathlib import Path

    sc = tvadapt.scenario(str(Path(__file__).with_name("filling_arm_check.toml")))
    scm = with_settings(sc, {"plant.simulator": "mujoco", "plant.mjcf": "filling-arm", "plant.mujoco_bodies": {"payload": "m_p"}})
    rb, rm = tvadapt.simulate(sc), tvadapt.simulate(scm)
    assert np.abs(rb.q - rm.q).max() < 1e-4
    assert np.abs(rb.e).max() > 1e-2  # the payload does disturb the loop
    monkeypatch.setattr(MujocoPlant, "parameter_force", lambda self, rate: np.zeros(self.n))
    assert np.abs(rb.q - tvadapt.simulate(scm).q).max() > 1e-3


def test_loop_faults_act_as_in_the_engine():
    """Noise, spikes, drop-outs and a slew limit with the scenario's seed: the same draws on both plants,
    so the two runs stay as close as without faults; a velocity limit stops the run the same way."""
    faults = {"loop.position_noise": 2e-5, "loop.spike_probability": 0.01, "loop.spike_size": 1e-3,
              "loop.dropout_probability": 0.05, "loop.rate_limit": [1e4, 1e3]}
    sc = with_settings(tvadapt.scenario("paper-two-link-ideal"), {"loop.duration": 0.5, "loop.settle_time": 0.0, **faults})
    rb, rm = tvadapt.simulate(sc), tvadapt.simulate(with_settings(sc, MJ))
    assert np.array_equal(rb.q_meas[0] - rb.q[0], rm.q_meas[0] - rm.q[0])  # the same noise and spike draws
    assert np.any(np.abs(rb.q_meas - rb.q) > 5e-4)  # spikes happened
    held_b, held_m = (np.all(r.tau[1:] == r.tau[:-1], axis=1) for r in (rb, rm))  # lost commands: torque held
    assert held_b.sum() > 5 and np.array_equal(held_b, held_m)
    assert np.abs(np.diff(rm.tau, axis=0)).max(axis=0) == pytest.approx([1e4 * 0.002, 1e3 * 0.002])  # the slew limit binds
    clean = with_settings(sc, {"loop.position_noise": 0.0, "loop.spike_probability": 0.0, "loop.dropout_probability": 0.0,
                               "loop.rate_limit": []})
    gap_clean = np.abs(tvadapt.simulate(clean).q - tvadapt.simulate(with_settings(clean, MJ)).q).max()
    assert np.abs(rb.q - rm.q).max() < max(10 * gap_clean, 1e-6)
    stop = with_settings(sc, {**MJ, "loop.velocity_limit": [1.0, 1e3]})
    r = tvadapt.simulate(stop)
    assert r.status == "diverged" and "loop.velocity_limit" in r.message and not r.complete
    assert r.t.shape[0] == tvadapt.simulate(with_settings(stop, {"plant.simulator": "builtin"})).t.shape[0]


def test_compiled_and_python_controller_give_the_same_run_bit_for_bit():
    pytest.importorskip("numba")
    from tvadapt.simulation._mujoco import simulate_mujoco

    sc = with_settings(tvadapt.scenario("paper-two-link"), {**MJ, "loop.duration": 0.3, "loop.settle_time": 0.0})
    a, b = simulate_mujoco(sc, engine="python"), simulate_mujoco(sc, engine="compiled")
    for k in ("q", "dq", "q_meas", "dq_meas", "tau", "tau_cmd", "theta", "s", "robust", "phi_hat", "d_hat"):
        assert np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True), k


# every sensing and actuation fault at once: the declared c_r is exceeded, and the run says so
@pytest.mark.filterwarnings("ignore::tvadapt._errors.BoundExceededWarning")
def test_the_mujoco_loop_is_the_builtin_loop_stage_for_stage(monkeypatch):
    """Issue 7 (one staged chain): with MuJoCo replaced by the built-in plant's own RK4 substeps, the MuJoCo loop gives
    the built-in loop's Result bit for bit: the same sensing (quantiser, differenced and filtered velocity, noise,
    spikes), the same controller step, the same actuation (delay, drop-out, saturation, slew rate) and the same
    divergence checks, stage for stage. Exact equality, not a tolerance: both run the kernel's own stage functions
    (engine="python" on both sides; compiled and uncompiled are bitwise equal, tests/test_engine.py)."""
    import tvadapt.simulation._mujoco as mp
    from tvadapt.controllers._build import build_design
    from tvadapt.engine import _kernel as kernel
    from tvadapt.engine._build import engine_for
    from tvadapt.engine._pack import loop_arrays
    from tvadapt.scenarios._plant import Plant

    faults = {"loop.delay": 1, "loop.position_noise": 1e-4, "loop.spike_probability": 0.05, "loop.spike_size": 0.01,
              "loop.dropout_probability": 0.2, "loop.rate_limit": [20000.0, 5000.0], "loop.duration": 0.3,
              "loop.settle_time": 0.1}
    sc = with_settings(tvadapt.scenario("paper-two-link"), faults)

    class BuiltinPlantAsMujoco:
        """MujocoPlant's interface over the built-in plant: the kernel's RK4 substeps on the engine's signal tables."""

        def __init__(self, spec, n, h, dist):
            plant = Plant.from_spec(sc.plant_spec)
            D = build_design(sc, None, plant)
            lim = np.asarray(sc.loop.torque_limit, float)
            self.LA = loop_arrays(sc, plant, D, int(round(sc.loop.Ts / sc.loop.substep)), lim)
            self.fns = engine_for(plant.model, D.model, False).fns
            self.friction = plant.friction
            self.model = SimpleNamespace(opt=SimpleNamespace(integrator=1, timestep=h))

        def reset(self, q0, dq0):
            self.q, self.dq = np.array(q0, float), np.array(dq0, float)

        def tabulate(self, t0, count):
            pass

        def advance(self, k, tau, nsub):
            L, n = self.LA, self.q.shape[0]
            rate = L.dphi_step > 0 or np.any(L.dphi_tab != 0.0)
            qn, dqn, W, WM = np.empty(n), np.empty(n), np.empty((11, n)), np.empty(4 * n * n)
            for i in range(nsub):
                kernel.rk4_substep(self.fns, self.q, self.dq, tau, L.h, L.phi_tab, L.phi_step, L.dphi_tab, L.dphi_step, rate,
                                   L.dist_tab, L.dist_step, L.friction, 3 * (k * nsub + i), qn, dqn, W, WM)
                self.q, self.dq = qn.copy(), dqn.copy()
            return self.q.copy(), self.dq.copy(), tau.copy()

    monkeypatch.setattr(mp, "MujocoPlant", BuiltinPlantAsMujoco)
    builtin = tvadapt.simulate(sc, engine="python")
    staged = tvadapt.simulate(with_settings(sc, MJ), engine="python")
    assert staged.extra["simulator"] == "mujoco" and builtin.status == staged.status == "ok"
    assert np.any(builtin.tau[1:, 0] == builtin.tau[:-1, 0])  # drop-outs held the torque: the faults are in play
    for k in ("t", "t0", "q", "dq", "q_meas", "dq_meas", "qd", "dqd", "tau", "tau_cmd", "robust", "s", "theta", "phi_hat",
              "d_hat"):
        np.testing.assert_array_equal(getattr(staged, k), getattr(builtin, k), err_msg=k)
