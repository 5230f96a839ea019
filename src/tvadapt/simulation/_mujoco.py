"""A plant that MuJoCo integrates, in tvadapt's sampled-data loop (extra ``mujoco``: ``pip install 'tvadapt[mujoco]'``).

Scenario keys (``[plant]``): ``simulator = "mujoco"``, ``mjcf`` (a shipped asset name, e.g.
``"two-link"``, or a path; or ``"from-urdf"``: the plant model's own URDF, for a model read from one,
:mod:`tvadapt.models._urdf_mujoco`, integrated by RK4 as the shipped MJCFs are) and
``mujoco_bodies = { body = "physical parameter" }``: the body's mass
follows that parameter's signal (``[plant] physical``) and its inertia scales with the mass.

What the loop does, per control period ``Ts`` (the same loop as :mod:`tvadapt.simulation._loop`: the same
controller, the engine's flat step ``realtime_step_flat``, compiled when numba is there, and the
engine's own sensing and actuation stages, ``kernel.sense`` and ``kernel.actuate``):
quantise the position, difference and filter the velocity,
run the law, delay and saturate the command, hold it (zero-order hold) over ``Ts / substep``
MuJoCo steps of ``substep`` seconds with the MJCF's integrator (the shipped assets use RK4).

Per MuJoCo step:

* **Time-varying masses.** ``body_mass`` and ``body_inertia`` are written from the signals at the
  step's midpoint, then ``mj_setConst`` recomputes the constants MuJoCo derives from them at
  compile time (``body_subtreemass``, ``dof_invweight0``, ``actuator_acc0``, ...). The joint-space
  inertia is rebuilt from ``body_mass`` at every step anyway, but the constraint solver's
  regularisation of joint friction (``frictionloss``) uses ``dof_invweight0``: without
  ``mj_setConst`` the friction behaves as for the old mass (``tests/test_mujoco_plant.py``
  measures it against a model compiled with the new mass).
* **The F term of (1).** MuJoCo knows nothing of mass that changes in time; tvadapt's plant (1) has
  ``F dq = M(q, dphi/dt) dq``. For each varying body it is ``dm/dt (Jp^T Jp + Jr^T R i R^T Jr) dq``
  (the body's centre-of-mass Jacobians, ``i`` its inertia per kg), applied through
  ``qfrc_applied`` with the sign of (1), so that both simulators integrate the same plant.
* **Disturbances** ``d(t)`` of ``[plant] disturbance``: added to ``qfrc_applied``.
* **Friction** is MuJoCo's own: ``dof_damping`` (viscous) and ``dof_frictionloss`` (Coulomb, a
  soft constraint, not tvadapt's ``sgn``); the scenario's ``viscous``/``coulomb``, when given,
  are written into the model, else the MJCF's values are used (and reported to the controllers
  that take friction as known).
* **Actuator limits** are MuJoCo's: the command goes to the joint's ``motor`` actuator
  (``ctrl = tau / gear``), clamped by its ``ctrlrange``/``forcerange``; joints without an actuator
  get the torque through ``qfrc_applied``. The logged ``tau`` is ``qfrc_actuator`` (what the joint
  received).

External signals and masses are frozen over each MuJoCo step at its midpoint (second order in the
step), and the F term at the step's start velocity. The ``[loop]`` faults (position noise and
spikes, lost commands, slew rate, position and velocity limits) act as in tvadapt's engine, with
the same random draws (:func:`tvadapt.engine._faults.fault_tables`). This loop is plain Python over
MuJoCo calls (not compiled).
"""

from __future__ import annotations

import time

import numpy as np

from .._errors import ScenarioError
from ..assets import asset_path
from ..controllers._build import build_design
from ..controllers._lyapunov import lyapunov_function
from ..models._reduction import design_view
from ..scenarios._plant import Plant
from ..scenarios._robot import plant_label
from ..scenarios._scenario import Scenario
from ..scenarios._schema import Signal
from ..scenarios._signals import SineBank
from ._result import Result
from ._step import estimated_functions


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise ImportError("the MuJoCo plant needs MuJoCo: pip install 'tvadapt[mujoco]'") from None
    return mujoco


def load_mjcf(name_or_path, where: str = "plant.mjcf"):
    """An ``MjModel`` from a shipped MJCF asset name or a path (ScenarioError naming ``where`` if absent or invalid)."""
    mujoco = _mujoco()
    path = asset_path(name_or_path, "mjcf", where)
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise ScenarioError(f"{where}: MuJoCo cannot load {path}: {str(exc).splitlines()[0]}") from None


FROM_URDF = "from-urdf"


def load_from_urdf(plant_model, where: str = "plant.mjcf"):
    """An ``MjModel`` of the plant model's own URDF (:func:`tvadapt.models._urdf_mujoco.mujoco_urdf`), RK4."""
    mujoco = _mujoco()
    if getattr(plant_model, "chain", None) is None or not getattr(plant_model, "source", ""):
        name = getattr(plant_model, "name", plant_model)
        raise ScenarioError(f"{where}: {FROM_URDF!r} needs a plant model read from a URDF (tvadapt.models._urdf_chain), "
                            f"not {name!r}")
    from ..models._urdf_mujoco import mujoco_urdf
    path = mujoco_urdf(plant_model)
    try:
        m = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise ScenarioError(f"{where}: MuJoCo cannot load {path}: {str(exc).splitlines()[0]}") from None
    names = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt))
    if names != tuple(plant_model.joint_names):  # pragma: no cover - the conversion keeps the chain's joints
        raise ScenarioError(f"{where}: MuJoCo's joints {names} are not the model's {plant_model.joint_names}")
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    return m


def dynamics_terms(model, data, q, dq):
    """(M, C dq, g) of the MJCF at (q, dq): ``mj_fullM`` and ``qfrc_bias`` = C dq + g (no friction, no damping)."""
    mujoco = _mujoco()
    data.qpos[:] = q
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    g = data.qfrc_bias.copy()
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    data.qvel[:] = dq
    mujoco.mj_forward(model, data)
    return M, data.qfrc_bias.copy() - g, g


class MujocoPlant:
    """The MJCF, its time-varying bodies and external disturbance; stepped by :meth:`advance`."""

    def __init__(self, spec, n: int, h: float, disturbance: SineBank | None = None, plant_model=None):
        """``spec`` the scenario's ``[plant]``, ``n`` the plant model's joints, ``h`` the MuJoCo step; ``plant_model``
        the plant's model for ``mjcf = "from-urdf"`` (default: the model ``spec.model`` names)."""
        mujoco = _mujoco()
        if not spec.mjcf:
            raise ScenarioError("plant.mjcf: needed with simulator = 'mujoco' (a shipped asset name or an MJCF path)")
        if spec.mjcf == FROM_URDF:
            if plant_model is None:
                from ..scenarios._robot import plant_model as model_of
                plant_model = model_of(spec)
            m = load_from_urdf(plant_model)
        else:
            m = load_mjcf(spec.mjcf)
        self.model = m
        self.data = mujoco.MjData(m)
        self.scratch = mujoco.MjData(m)  # mj_setConst works on an mjData of its own
        if m.nv != n or m.nq != n:
            raise ScenarioError(f"plant.mjcf: the MJCF has nq = {m.nq}, nv = {m.nv}; the plant model {plant_label(spec)} has {n} joints "
                                "(hinge or slide joints only, one per model joint, in the same order)")
        self.n = n
        self.h = h
        self.disturbance = disturbance if disturbance is not None else SineBank([Signal()] * n)
        m.opt.timestep = h
        if spec.viscous:
            m.dof_damping[:] = spec.viscous
        if spec.coulomb:
            m.dof_frictionloss[:] = spec.coulomb
        self.friction = np.concatenate([m.dof_damping.copy(), m.dof_frictionloss.copy()])
        # joint -> actuator (ctrl = tau / gear)
        self.actuator = np.full(n, -1)
        self.gear = np.ones(n)
        for a in range(m.nu):
            if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or m.actuator_dyntype[a] != mujoco.mjtDyn.mjDYN_NONE \
                    or m.actuator_biastype[a] != mujoco.mjtBias.mjBIAS_NONE or m.actuator_gainprm[a, 0] != 1.0:
                raise ScenarioError(f"plant.mjcf: actuator {a} must be a <motor> on a joint (gain 1, no dynamics)")
            j = m.jnt_dofadr[m.actuator_trnid[a, 0]]
            if self.actuator[j] >= 0:
                raise ScenarioError(f"plant.mjcf: joint {j} has more than one actuator")
            self.actuator[j] = a
            self.gear[j] = m.actuator_gear[a, 0]
        # time-varying bodies
        self.bodies = []
        names = []
        physical = getattr(spec, "physical", {})  # [plant] physical (tvadapt.models.symbolic's field)
        for body, pname in spec.mujoco_bodies.items():
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
            if b < 0:
                raise ScenarioError(f"plant.mujoco_bodies.{body}: no body of that name in the MJCF")
            if pname not in physical:
                raise ScenarioError(f"plant.mujoco_bodies.{body}: {pname!r} is not a physical parameter of [plant] physical"
                                    f" (have: {', '.join(physical) or 'none'})")
            if not m.body_mass[b] > 0:
                raise ScenarioError(f"plant.mujoco_bodies.{body}: the MJCF body's nominal mass must be > 0 (it sets the inertia per kg)")
            self.bodies.append((b, m.body_inertia[b].copy() / m.body_mass[b]))
            names.append(pname)
        self.masses = SineBank([physical[p] for p in names]) if names else None
        self.jacp = np.zeros((3, m.nv))
        self.jacr = np.zeros((3, m.nv))
        if self.masses is not None:
            self.set_masses(self.masses.value(0.0))

    def set_masses(self, mass) -> None:
        """Body masses (one per varying body) and their inertias, then MuJoCo's derived constants (mj_setConst)."""
        for (b, per_kg), mb in zip(self.bodies, mass, strict=True):
            self.model.body_mass[b] = mb
            self.model.body_inertia[b] = per_kg * mb
        _mujoco().mj_setConst(self.model, self.scratch)

    def parameter_force(self, rate) -> np.ndarray:
        """F dq = M(q, dphi/dt) dq of (1) for the varying bodies' mass rates, at the current state (kinematics must be current)."""
        out = np.zeros(self.n)
        mujoco = _mujoco()
        d, dq = self.data, self.data.qvel
        for (b, per_kg), mdot in zip(self.bodies, rate, strict=True):
            if mdot == 0.0:
                continue
            mujoco.mj_jacBodyCom(self.model, d, self.jacp, self.jacr, b)
            R = d.ximat[b].reshape(3, 3)
            w = self.jacr @ dq
            out += mdot * (self.jacp.T @ (self.jacp @ dq) + self.jacr.T @ (R @ (per_kg * (R.T @ w))))
        return out

    def tabulate(self, t0: float, steps: int) -> None:
        """Masses, mass rates and d(t) at the midpoints of ``steps`` MuJoCo steps from ``t0``, before the loop
        (vectorised ``values(times, order)``, as the shared signal interface intends)."""
        times = t0 + (np.arange(steps) + 0.5) * self.h
        self.times = times
        self.dist_tab = self.disturbance.values(times, 0)
        if self.masses is not None:
            self.mass_tab = self.masses.values(times, 0)
            self.rate_tab = self.masses.values(times, 1)

    def reset(self, q0, dq0) -> None:
        mujoco = _mujoco()
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q0
        self.data.qvel[:] = dq0
        mujoco.mj_forward(self.model, self.data)

    def advance(self, k: int, tau, nsub: int):
        """Hold joint torques ``tau`` over MuJoCo steps ``k*nsub .. (k+1)*nsub - 1`` of the table; return the state
        and the torque the joints received."""
        mujoco = _mujoco()
        m, d = self.model, self.data
        direct = np.where(self.actuator < 0, tau, 0.0)
        has = self.actuator >= 0
        d.ctrl[self.actuator[has]] = tau[has] / self.gear[has]
        received = None
        for i in range(k * nsub, (k + 1) * nsub):
            force = direct + self.dist_tab[i]
            if self.masses is not None:
                if i == 0 or np.any(self.mass_tab[i] != self.mass_tab[i - 1]):  # constant between ramps: nothing to redo
                    self.set_masses(self.mass_tab[i])
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                force = force - self.parameter_force(self.rate_tab[i])
            d.qfrc_applied[:] = force
            mujoco.mj_step(m, d)
            if received is None:
                received = d.qfrc_actuator + direct
        assert received is not None  # nsub >= 1 steps
        return d.qpos.copy(), d.qvel.copy(), received.copy()


def simulate_mujoco(scenario: Scenario, controller: str | None = None, progress: bool | None = None,
                    engine: str = "auto") -> Result:
    """:func:`tvadapt.simulation._loop.simulate` with MuJoCo integrating the plant (``[plant] simulator = "mujoco"``).

    The controller is the engine's flat step (the real-time controller's, bitwise equal to
    :func:`tvadapt.simulation._step.step`), compiled when ``engine`` allows it, else run by Python.
    """
    if engine not in ("auto", "compiled", "python"):
        raise ValueError(f"engine must be 'auto', 'compiled' or 'python', got {engine!r}")
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _simulate(scenario, controller, engine)


def _simulate(scenario: Scenario, controller: str | None, engine: str) -> Result:
    from ..engine import _kernel as kernel
    from ..engine._pack import design_arrays, flat_design, flat_state, loop_arrays
    from ..scenarios._validate import check_loop
    from ._engines import kernel_for
    from ._status import reflex_message, refused_message, state_message

    nsub = check_loop(scenario)
    L = scenario.loop
    Ts = scenario.loop.substep if L.mode == "continuous" else L.Ts
    plant = Plant.from_spec(scenario.plant_spec)  # the same plant on tvadapt's side: design, true phi(t), V
    mj = MujocoPlant(scenario.plant_spec, plant.n, Ts / nsub, plant.dist)
    plant.friction = mj.friction  # what the plant really has, for the controllers that take friction as known
    D = build_design(scenario, controller, plant)
    n, nc, n_theta = plant.n, D.joints.shape[0], D.n_theta
    if L.torque_limit and len(L.torque_limit) != n:
        raise ScenarioError(f"loop.torque_limit: needs {n} entries (one per plant joint)")
    limit = np.asarray(L.torque_limit, float) if L.torque_limit else None
    n_samples = int(round(L.duration / Ts))
    view = design_view(plant, D)
    # the sampled-data chain's stages (sensing, actuation, the state checks) are the engine's own functions
    # (tvadapt.engine._kernel.sense / actuate / state_status, run by Python here) on the engine's loop arrays:
    # the same settings, fault draws and desired trajectory as the built-in loop, stage for stage
    from ._memory import check_memory
    check_memory(scenario, plant, D, nsub)  # refused with the number before any table is allocated
    LA = loop_arrays(scenario, plant, D, nsub, limit)
    if LA.N != n_samples or LA.Tc != Ts:  # pragma: no cover - both are the controller's period
        raise RuntimeError("simulate_mujoco: the engine's loop arrays disagree with the MuJoCo loop's period")

    log = {k: np.full((n_samples, w), np.nan) for k, w in dict(
        q=n, dq=n, q_meas=n, dq_meas=n, qd=nc, dqd=nc, tau=n, tau_cmd=n, robust=nc, s=nc,
        theta=n_theta, phi_hat=D.model.m, d_hat=nc).items()}
    if view is not None:
        log["phi_true"] = np.full((n_samples, D.model.m), np.nan)
        log["d_true"] = np.full((n_samples, nc), np.nan)
    t0_log = np.zeros(n_samples)
    K = kernel_for(plant.model, D.model, engine)
    # the controller is the kernel's one flat step (the real-time controller's), fed the desired rows of the loop's table
    F, I = flat_design(design_arrays(D))
    S, C, R = flat_state(D)
    desired = np.empty((3, nc))
    qd_tab, dqd_tab, ddqd_tab = LA.qd_tab, LA.dqd_tab, LA.ddqd_tab
    tau_cmd = np.empty(n)
    mj.reset(plant.q0, plant.dq0)
    mj.tabulate(0.0, n_samples * nsub)
    q, dq = plant.q0.copy(), plant.dq0.copy()
    q_meas, dq_meas, q_prev, v_filt = np.empty(n), np.empty(n), np.empty(n), dq.copy()
    pending, head = np.zeros((max(LA.delay, 1), n)), 0
    tau_app = np.zeros(n)  # before the first sample the actuator holds 0
    cmd_prev = np.zeros(n)  # the last command, for the torque-rate reflex
    status, message, done = "ok", "", n_samples
    t_wall = time.monotonic()
    for k in range(n_samples):
        t = k * Ts
        kernel.sense(LA, k, q, dq, q_meas, dq_meas, q_prev, v_filt)
        phi_hat, d_hat = estimated_functions(D, R.theta, int(R.count[0]) * Ts)
        theta_before, t0_before = R.theta.copy(), float(R.t0[0])
        kd = k + D.lookahead
        desired[0], desired[1], desired[2] = qd_tab[kd], dqd_tab[kd], ddqd_tab[kd]
        stepped = K.realtime_step_flat(F, I, S, C, t, q_meas, dq_meas, tau_cmd, desired)
        if stepped != 1:
            tau_cmd[:] = np.nan  # a measurement the law refuses: a non-finite torque below, as in kernel.run_loop
        reflex = kernel.torque_rate_reflex(LA, tau_cmd, cmd_prev)
        head = kernel.actuate(LA, k, tau_cmd, pending, head, tau_app)
        if not (np.all(np.isfinite(tau_app)) and np.all(np.isfinite(R.theta))):
            status, message, done = "diverged", f"non-finite torque or estimate at t = {t:.6g} s: tau = {tau_app}", k + 1
            if stepped == kernel.REFUSED_STEP:  # the law refused its result, as kernel.run_loop reports it
                message = refused_message(t, q_meas, dq_meas)
            received = tau_app.copy()
            q_next = dq_next = None
        elif reflex >= 0:  # the robot stops, as in kernel.run_loop: the sample logged, the plant not advanced
            status, done = "reflex", k + 1
            received = tau_app.copy()
            q_next = dq_next = None
        else:
            q_next, dq_next, received = mj.advance(k, tau_app.copy(), nsub)
        row = dict(q=q, dq=dq, q_meas=q_meas, dq_meas=dq_meas, qd=qd_tab[k], dqd=dqd_tab[k], tau=received,
                   tau_cmd=tau_cmd, robust=R.robust, s=R.s, theta=theta_before, phi_hat=phi_hat, d_hat=d_hat)
        if view is not None:
            row["phi_true"], row["d_true"] = view(t, q, dq, received)
        for key, v in row.items():
            log[key][k] = v
        t0_log[k] = t0_before
        if status != "ok":
            if status == "reflex":
                message = reflex_message(done, Ts, log["tau_cmd"], LA.torque_rate_limit)
            break
        assert q_next is not None and dq_next is not None  # advanced: the torque was finite
        q, dq = q_next, dq_next
        code = kernel.state_status(LA, q, dq)
        if code != kernel.OK:
            done = k + 1
            status, message = "diverged", state_message(code, done, Ts, q, dq, LA)
            break
    times = np.arange(done) * Ts
    log = {k: v[:done] for k, v in log.items()}
    V = lyapunov_function(D, plant, times, t0_log[:done], log) if view is not None else None
    m = mj.model
    integrator = {0: "Euler", 1: "RK4", 2: "implicit", 3: "implicitfast"}.get(int(m.opt.integrator), str(int(m.opt.integrator)))
    extra = {"simulator": "mujoco", "mujoco_integrator": integrator, "mujoco_timestep": float(m.opt.timestep),
             "wall_time": time.monotonic() - t_wall}
    return Result(scenario=scenario, controller=D.name, design=D, t=times, t0=t0_log[:done],
                  V=V, status=status, message=message, complete=(done == n_samples), extra=extra, **log)

__all__ = ["simulate_mujoco", "MujocoPlant", "load_mjcf", "dynamics_terms"]
