"""Controller = design data + state, stepped by one function (state in, state out).

``Design`` is the frozen data of law (10)/(15)-(17) (its arithmetic: :mod:`tvadapt.equations._law`); :func:`init_state`
and :func:`tvadapt.simulation._step.step` are the whole controller. Every named controller is a ``Design``, made
by :func:`tvadapt.controllers.build_design` from its :class:`~tvadapt.controllers.Family`:

* ``taylor-adaptive``: orders p_j, r, interval T, residue bounds (5), (7), (9);
* ``slotine-li``: p_j = 1, r = 0, no robust term, no intervals;
* ``slotine-li-bias``: the same plus a constant disturbance estimate (r = 1);
* ``slotine-li-bias-rate``: the same plus a constant-velocity disturbance model (r = 2) re-expanded
  at every sample, no intervals (``reexpand``: "one more integrator" without the paper's scheme);
* ``robust`` (22): p_j = 1, nothing adapts (Gamma = 0), the estimates fixed at nominal
  values, the robust term from worst-case bounds on the parameter error, rate and disturbance;
* ``pd-ff``: nominal feed-forward along the desired trajectory plus ``-Kv s``
  (= PD with Kp = Kv Lambda, Kd = Kv).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..engine._pack import Reset
from ..models import MechanicalModel
from ..scenarios._motion import MotionBank
from ..scenarios._signals import SineBank


@dataclass(frozen=True, eq=False)
class Design:
    name: str
    model: MechanicalModel  # design model, on the controlled joints
    joints: np.ndarray  # int, controlled plant joints
    open_loop: np.ndarray  # (n_plant,) torque on the other joints
    desired: SineBank | MotionBank  # q_d per controlled joint: its signals, or a planner's motion (control.motion)
    Kv: np.ndarray
    lam: np.ndarray
    Ts: float
    interval_samples: int  # 0: never reset
    reset: Reset  # the boundary rule (a Reset is its name, a str)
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
    lookahead: int = 0  # samples: the law computed for the time its torque applies (docs/method.md (L1)-(L3))
    prediction: str = "desired"  # over the lookahead: "desired" (L1) or "model" (L4)
    reexpand: bool = False  # d_hat re-expanded at every sample, no intervals (slotine-li-bias-rate, (B1)-(B3))

    @property
    def n_theta(self) -> int:
        """The number of estimates (the length of theta: Taylor coefficients, friction, disturbance coefficients)."""
        return self.theta0.shape[0]

    @property
    def pmax(self) -> int:
        """The Taylor basis's length: the largest order (p_j or r, at least 1) plus one."""
        return int(max([1, self.order_d] + list(self.order_phi))) + 1

    @property
    def interval(self) -> float:
        """The interval T in seconds (``interval_samples`` samples of ``Ts``; inf: one interval, never reset)."""
        return self.interval_samples * self.Ts if self.interval_samples else float("inf")

    @property
    def gamma_safe(self) -> np.ndarray:
        """Gamma's diagonal for the projection's metric; 1 where an entry does not adapt."""
        return np.where(self.gamma > 0, self.gamma, 1.0)

    @property
    def adapts(self) -> bool:
        """True if any estimate adapts (some Gamma entry > 0); False for the robust law and PD plus feed-forward."""
        return bool(np.any(self.gamma > 0))


class ControllerState(NamedTuple):
    theta: np.ndarray  # the estimates
    count: int  # type: ignore[assignment]  # samples since the start of the current interval (shadows tuple.count)
    t0: float  # start of the current interval
    # the commands in flight, oldest first (lookahead x controlled joints, flattened): the state of
    # prediction = "model" (docs/method.md (L4)); empty (None) otherwise
    sent: np.ndarray | None = None


def sent_length(D: Design) -> int:
    """How many numbers the commands in flight hold (ControllerState.sent): lookahead x controlled joints with the
    model prediction, else none."""
    return int(D.lookahead) * int(D.joints.shape[0]) if D.prediction == "model" else 0


def init_state(D: Design, t0: float = 0.0) -> ControllerState:
    """The state a controller starts from: the design's initial estimates, the interval started at ``t0``, no command
    in flight."""
    return ControllerState(D.theta0.copy(), 0, t0, np.zeros(sent_length(D)))
