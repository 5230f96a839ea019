"""The model prediction over the delay, ``control.gains.prediction = "model"`` (docs/method.md (L4)-(L6)).

The prediction is checked against an independent integration: the design model's own M, C and g
(``mass_matrix``, ``coriolis_matrix``, ``gravity``, not the regressors the law uses), the estimated
friction and disturbance, integrated by SciPy's adaptive Runge-Kutta at rtol 1e-12 under the same held
commands. The law takes one RK4 step per sample (Ts = 2 ms): its error is the RK4 local error
Ts^5/120 |x^(5)| per sample, about 3e-14 |x^(5)|; with |x^(5)| of order 1e3 here (2 rad/s joints,
polynomial estimates of a few terms) that is ~1e-11, so 1e-9 rad and 1e-7 rad/s bound it with room for
SciPy's own error and fail for any wrong term (a sign or a missing M(q, dphi) dq moves the state by
> 1e-6 over 4 ms).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import tvadapt
from test_controller import two_link_same_model
from tvadapt._errors import ScenarioError
from tvadapt.controllers._build import build_design
from tvadapt.controllers._design import init_state, sent_length
from tvadapt.engine import _kernel as kernel
from tvadapt.engine._build import engine_for, numba_available
from tvadapt.engine._pack import PREDICT_WORK_ROWS, design_arrays
from tvadapt.scenarios._io import with_settings
from tvadapt.simulation._realtime import Controller
from tvadapt.simulation._step import step

MODEL = {"loop.delay": 2, "control.gains.lookahead": 2, "control.gains.prediction": "model"}


def _design(settings=MODEL):
    sc = with_settings(two_link_same_model(), settings)
    return sc, build_design(sc, None, sc.plant)


def _estimates(D, rng):
    """Estimates with every kind of term non-zero: time-varying parameters, friction, a disturbance polynomial."""
    th = np.array(D.centre, float) + rng.uniform(-0.5, 0.5, D.n_theta) * np.asarray(D.half_width)
    return th


def _reference(D, theta, tau0, sent, q, dq):
    """The design model's motion under the held commands, from its M, C, g (SciPy, rtol 1e-12)."""
    model = D.model
    nc = D.joints.shape[0]
    m = D.order_phi.shape[0]
    ncoef = D.coef_param.shape[0]
    base = ncoef + D.fric_col.shape[0]

    def poly(tau):
        phi, dphi = np.zeros(m), np.zeros(m)
        for e in range(ncoef):
            i = int(D.coef_order[e])
            phi[D.coef_param[e]] += theta[e] * tau ** i
            if i > 0:
                dphi[D.coef_param[e]] += i * theta[e] * tau ** (i - 1)
        d = np.zeros(nc)
        for e in range(D.dist_joint.shape[0]):
            d[D.dist_joint[e]] += theta[base + e] * tau ** int(D.dist_order[e])
        return phi, dphi, d

    def rhs(tau, x, u):
        qq, vv = x[:nc], x[nc:]
        phi, dphi, d = poly(tau)
        fr = np.zeros(nc)
        for c, col in enumerate(D.fric_col):
            fr[col % nc] += theta[ncoef + c] * (vv[col] if col < nc else np.sign(vv[col - nc]))
        M = model.mass_matrix(qq, phi)
        b = u + d - model.coriolis_matrix(qq, vv, phi) @ vv - model.gravity(qq, phi) - model.mass_matrix(qq, dphi) @ vv - fr
        return np.concatenate([vv, np.linalg.solve(M, b)])

    x = np.concatenate([q, dq])
    Ts = D.Ts
    for j in range(D.lookahead):
        u = sent[j * nc:(j + 1) * nc]
        a = tau0 + j * Ts
        x = solve_ivp(rhs, (a, a + Ts), x, args=(u,), method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    return x[:nc], x[nc:]


@pytest.mark.parametrize("count", [0, 3])
def test_prediction_is_the_design_model_integrated_over_the_delay(count):
    sc, D = _design()
    A = design_arrays(D)
    fns = engine_for(None, D.model, compiled=False).fns
    rng = np.random.default_rng(7 + count)
    theta = _estimates(D, rng)
    nc, m = D.joints.shape[0], D.order_phi.shape[0]
    sent = rng.uniform(-30.0, 30.0, D.lookahead * nc)
    q = np.array([0.3, -0.8])
    dq = np.array([2.0, -1.5])  # no joint crosses dq = 0 within 4 ms: the Coulomb term stays smooth for SciPy
    tau0 = count * D.Ts
    got_q, got_dq = q.copy(), dq.copy()
    kernel.model_prediction_into(A.coef_param, A.coef_order, A.fric_col, A.dist_joint, A.dist_order, A.Ts, A.lookahead, fns,
                                 theta, tau0, sent, got_q, got_dq, np.zeros((nc, m)), np.zeros((nc, m)),
                                 np.zeros(PREDICT_WORK_ROWS * nc + 2 * m + nc * nc))
    ref_q, ref_dq = _reference(D, theta, tau0, sent, q, dq)
    assert np.max(np.abs(got_q - q)) > 1e-3  # the prediction moves the state (the comparison below is not trivial)
    np.testing.assert_allclose(got_q, ref_q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got_dq, ref_dq, rtol=0, atol=1e-7)


def test_the_law_remembers_the_commands_it_sent():
    """The state carries the last ``lookahead`` commands, oldest first: after each step its newest is that step's."""
    sc, D = _design()
    st = init_state(D)
    assert st.sent.shape == (sent_length(D),) == (2 * D.joints.shape[0],)
    rng = np.random.default_rng(3)
    history = []
    for k in range(5):
        tau, st, _ = step(D, st, k * D.Ts, rng.normal(0, 0.1, 2), rng.normal(0, 0.5, 2))
        history.append(tau[D.joints])
        expect = np.concatenate(([np.zeros(2)] + history)[-2:])
        np.testing.assert_array_equal(st.sent, expect)


@pytest.mark.skipif(not numba_available(), reason="the compiled real-time step needs numba")
def test_compiled_controller_step_equals_the_python_step_with_the_commands_in_flight():
    sc, D = _design()
    ctrl = Controller(D, "compiled")
    st = init_state(D)
    rng = np.random.default_rng(11)
    for k in range(40):
        t, q, dq = k * D.Ts, rng.normal(0, 0.2, 2), rng.normal(0, 1.0, 2)
        tau_c = ctrl.step(t, q, dq)
        tau_p, st, _ = step(D, st, t, q, dq)
        np.testing.assert_array_equal(tau_c, tau_p)
    np.testing.assert_array_equal(ctrl.state.sent, st.sent)
    np.testing.assert_array_equal(ctrl.state.theta, st.theta)
    ctrl.reset()
    assert not ctrl.state.sent.any()  # a reset forgets the commands in flight
    ctrl.state = st  # and the state put back carries them
    np.testing.assert_array_equal(ctrl.state.sent, st.sent)


def test_without_the_model_prediction_the_state_holds_no_commands():
    _, D = _design({"loop.delay": 1, "control.gains.lookahead": 1})
    assert D.prediction == "desired" and init_state(D).sent.shape == (0,)


@pytest.mark.parametrize("value, words", [("kinematic", "must be 'desired' or 'model'"), (3, "prediction")])
def test_a_bad_prediction_is_a_one_line_error(value, words):
    with pytest.raises(ScenarioError, match="prediction") as exc:
        sc = with_settings(two_link_same_model(), {"control.gains.prediction": value, "control.gains.lookahead": 1})
        build_design(sc, None, sc.plant)
    assert words in str(exc.value) and "\n" not in str(exc.value)


def test_a_model_prediction_longer_than_the_law_remembers_is_refused():
    with pytest.raises(ScenarioError, match="lookahead: at most 8"):
        _design({"loop.delay": 9, "control.gains.lookahead": 9, "control.gains.prediction": "model"})


def test_design_model_prediction_runs_the_delayed_single_link():
    """A closed loop with the model prediction runs and stays finite (paper-single-link, one sample of delay)."""
    sc = with_settings(tvadapt.scenario("paper-single-link"), {"loop.delay": 1, "control.gains.lookahead": 1,
                                                               "control.gains.prediction": "model", "loop.duration": 2.0})
    r = tvadapt.simulate(sc)
    assert r.status == "ok" and r.complete and np.all(np.isfinite(r.tau))


def test_the_design_searches_the_prediction_and_tune_keeps_the_scenarios():
    from tvadapt.experiments.tuning._space import space_for
    from tvadapt.scenarios._schema import to_dict
    sc = with_settings(tvadapt.scenario("paper-two-link"), {"loop.delay": 1})
    tune = space_for(sc, to_dict(sc), "taylor-adaptive")
    design = space_for(sc, to_dict(sc), "taylor-adaptive", prediction=True)
    assert "prediction" not in {v.name for v in tune.vars}
    var = next(v for v in design.vars if v.name == "prediction")
    x = [v.start() for v in design.vars]
    i = design.vars.index(var)
    for k, name in enumerate(("desired", "model")):
        x[i] = float(k)
        assert design.settings(x)["controllers.taylor-adaptive.prediction"] == name
