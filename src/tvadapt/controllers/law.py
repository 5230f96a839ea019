"""Controller = design data + state, stepped by one function (state in, state out).

``Design`` is the frozen data of law (10)/(15)-(17) (see :mod:`.core`); :func:`init_state`
and :func:`step` are the whole controller. Every named controller is a ``Design``:

* ``taylor-adaptive``: orders p_j, r, interval T, residue bounds (5), (7), (9);
* ``slotine-li``: p_j = 1, r = 0, no robust term, no intervals;
* ``slotine-li-bias``: the same plus a constant disturbance estimate (r = 1);
* ``robust`` (22): p_j = 1, nothing adapts (Gamma = 0), the estimates fixed at nominal
  values, the robust term from worst-case bounds on the parameter error, rate and disturbance;
* ``pd-ff``: nominal feed-forward along the desired trajectory plus ``-Kv s``
  (= PD with Kp = Kv Lambda, Kd = Kv).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial
from typing import NamedTuple

import numpy as np

from ..models import MechanicalModel, friction_regressor
from ..projection import clip_to_set, project_step
from ..signals import SineBank
from ..taylor import basis, basis_integral, taylor_shift
from .core import law_increment, law_torque, tracking_errors

RESETS = ("recentre", "hold", "restart")


@dataclass(frozen=True, eq=False)
class Design:
    name: str
    model: MechanicalModel  # design model, on the controlled joints
    joints: np.ndarray  # int, controlled plant joints
    open_loop: np.ndarray  # (n_plant,) torque on the other joints
    desired: SineBank  # q_d per controlled joint
    Kv: np.ndarray
    lam: np.ndarray
    Ts: float
    interval_samples: int  # 0: never reset
    reset: str
    coef_param: np.ndarray  # int, per Taylor entry: parameter index j
    coef_order: np.ndarray  # int, per Taylor entry: order i
    fric_col: np.ndarray  # int, friction columns estimated/used
    friction_sign: str  # "dqr" or "dq"
    dist_joint: np.ndarray  # int, per disturbance entry: controlled-joint index
    dist_order: np.ndarray  # int, per disturbance entry: order j
    theta0: np.ndarray
    gamma: np.ndarray  # diagonal of Gamma, 0 where nothing adapts
    centre: np.ndarray
    half_width: np.ndarray
    group: np.ndarray  # int, projection group per entry
    eps: np.ndarray  # per group
    q_exp: np.ndarray  # per group
    group_names: tuple[str, ...]
    dphi: np.ndarray  # residue bounds per parameter: |delta_phi| (5)
    ddphi: np.ndarray  # |d delta_phi/dt| (7)
    dd: np.ndarray  # |delta_d| (9), per controlled joint
    residue_elapsed: bool
    order_phi: np.ndarray  # int, p_j
    order_d: int  # r
    boundary_layer: float
    feedforward_desired: bool  # pd-ff
    theta_names: tuple[str, ...]
    c_phi: np.ndarray  # c_p per parameter (for "elapsed" residue window)
    c_d: np.ndarray

    @property
    def n_theta(self) -> int:
        return self.theta0.shape[0]

    @property
    def pmax(self) -> int:
        return int(max([1, self.order_d] + list(self.order_phi))) + 1

    @property
    def interval(self) -> float:
        return self.interval_samples * self.Ts if self.interval_samples else float("inf")

    @property
    def gamma_safe(self) -> np.ndarray:
        """Gamma's diagonal for the projection's metric; 1 where an entry does not adapt."""
        return np.where(self.gamma > 0, self.gamma, 1.0)

    @property
    def adapts(self) -> bool:
        return bool(np.any(self.gamma > 0))


class ControllerState(NamedTuple):
    theta: np.ndarray  # the estimates
    count: int  # samples since the start of the current interval
    t0: float  # start of the current interval


class StepInfo(NamedTuple):
    s: np.ndarray  # e_v per controlled joint
    e: np.ndarray
    robust: np.ndarray  # the robust term rho * sgn(s) subtracted
    tau_elapsed: float  # t - t0


def init_state(D: Design, t0: float = 0.0) -> ControllerState:
    return ControllerState(D.theta0.copy(), 0, t0)


def _residues(D: Design, tau_):
    """Residue bounds (5), (7), (9): over the whole interval, or at the elapsed tau_."""
    if not D.residue_elapsed:
        return D.dphi, D.ddphi, D.dd
    p = D.order_phi
    dphi = np.array([D.c_phi[j] * tau_**p[j] / factorial(p[j]) for j in range(p.shape[0])])
    ddphi = np.array([D.c_phi[j] * tau_**(p[j] - 1) / factorial(p[j] - 1) for j in range(p.shape[0])])
    r = D.order_d
    dd = D.c_d * (tau_**r / factorial(r) if r > 0 else 1.0)
    return dphi, ddphi, dd


def step(D: Design, state: ControllerState, t: float, q_full, dq_full):
    """One sample of law (10) and the exact-ZOH update of (15)-(17).

    Returns ``(tau, new_state, info)``; ``tau`` has one entry per plant joint.
    """
    q = np.asarray(q_full, float)[D.joints]
    dq = np.asarray(dq_full, float)[D.joints]
    qd = D.desired.value(t)
    dqd = D.desired.derivative(t, 1)
    ddqd = D.desired.derivative(t, 2)
    m = D.model
    e, de, s, dqr, ddqr = tracking_errors(q, dq, qd, dqd, ddqd, D.lam)
    tau_ = state.count * D.Ts
    pmax = D.pmax
    if D.feedforward_desired:
        Y1 = m.regressor(qd, dqd, dqd, ddqd)
        Y2 = np.zeros_like(Y1)
        Yf = friction_regressor(dqd, dqd)
    else:
        Y1 = m.regressor(q, dq, dqr, ddqr)
        Y2 = m.inertia_regressor(q, dq + dqr)
        Yf = friction_regressor(dq, dqr if D.friction_sign == "dqr" else dq)
    n = q.shape[0]
    Phi = np.empty((n, D.n_theta))
    dphi, ddphi, dd = _residues(D, tau_)
    u, robust = law_torque(s, Y1, Y2, Yf, state.theta, basis(tau_, pmax), D.Kv, D.coef_param, D.coef_order,
                           D.fric_col, D.dist_joint, D.dist_order, dphi, ddphi, dd, D.boundary_layer, Phi)
    theta = state.theta
    if D.adapts:
        delta = law_increment(s, Y1, Y2, Yf, basis_integral(tau_, tau_ + D.Ts, pmax), D.gamma, D.coef_param,
                              D.coef_order, D.fric_col, D.dist_joint, D.dist_order, Phi)
        theta = project_step(theta, delta, D.gamma_safe, D.centre, D.half_width, D.eps, D.q_exp,
                             D.group, len(D.group_names))
    count = state.count + 1
    t0 = state.t0
    if D.interval_samples and count >= D.interval_samples:
        theta = interval_reset(D, theta)
        count = 0
        t0 = t0 + D.interval
    tau = D.open_loop.copy()
    tau[D.joints] = u
    return tau, ControllerState(theta, count, t0), StepInfo(s, e, robust, tau_)


def interval_reset(D: Design, theta: np.ndarray) -> np.ndarray:
    """The estimates at an interval boundary (docs/method.md; the paper leaves this open)."""
    if D.reset == "hold":
        return theta
    theta = theta.copy()
    T = D.interval
    if D.reset == "restart":
        poly = np.zeros(theta.shape[0], bool)
        poly[: D.coef_param.shape[0]] = True
        poly[D.coef_param.shape[0] + D.fric_col.shape[0]:] = True
        theta[poly] = D.centre[poly]
        return theta
    # recentre: Taylor shift of each estimated polynomial to the new t0 (continuous estimate)
    for j in range(D.order_phi.shape[0]):
        idx = np.flatnonzero(D.coef_param == j)
        if idx.shape[0] > 1:
            order = D.coef_order[idx]
            theta[idx[np.argsort(order)]] = taylor_shift(theta[idx[np.argsort(order)]], T)
    base = D.coef_param.shape[0] + D.fric_col.shape[0]
    for a in range(D.joints.shape[0]):
        idx = base + np.flatnonzero(D.dist_joint == a)
        if idx.shape[0] > 1:
            order = D.dist_order[idx - base]
            theta[idx[np.argsort(order)]] = taylor_shift(theta[idx[np.argsort(order)]], T)
    return clip_to_set(theta, D.gamma_safe, D.centre, D.half_width, D.eps, D.q_exp, D.group,
                       len(D.group_names))


def estimated_functions(D: Design, theta: np.ndarray, tau_: float):
    """phi_hat(t) and d_hat(t): the estimated polynomials evaluated at tau_ = t - t0 (4), (8)."""
    m = D.order_phi.shape[0]
    phi_hat = np.zeros(m)
    for e in range(D.coef_param.shape[0]):
        phi_hat[D.coef_param[e]] += theta[e] * tau_ ** D.coef_order[e]
    n = D.joints.shape[0]
    d_hat = np.zeros(n)
    base = D.coef_param.shape[0] + D.fric_col.shape[0]
    for e in range(D.dist_joint.shape[0]):
        d_hat[D.dist_joint[e]] += theta[base + e] * tau_ ** D.dist_order[e]
    return phi_hat, d_hat
