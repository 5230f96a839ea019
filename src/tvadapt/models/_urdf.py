"""A tvadapt model from a URDF, computed numerically by Pinocchio (extra ``urdf``: ``pip install 'tvadapt[urdf]'``).

Pinocchio gives the joint-torque regressor ``Y(q, v, a)`` with ``Y Pi = M(q) a + C(q, v) v + g(q)``
for the stacked dynamic parameters ``Pi`` of every joint's body,
``pi_j = [m, mc_x, mc_y, mc_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` (inertia about the joint frame's
origin, ``I = I_C + m S(c)^T S(c)``). It does not give the Slotine-Li regressor
``Y1(q, dq, dqr, ddqr)`` of (2), which needs ``C(q, dq) dqr`` with two *different* velocities.

**The Christoffel C from h(v) = C(q, v) v.** With the Christoffel symbols
``Gamma_ijk = 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i)``, ``(C(q, v) w)_i = sum_jk Gamma_ijk v_k w_j``
is a bilinear form ``B(v, w)``, and ``Gamma_ijk = Gamma_ikj`` makes it symmetric. ``h(v) = B(v, v)``
is what the recursive Newton-Euler algorithm returns with zero acceleration and no gravity (the
Coriolis/centrifugal vector does not depend on how C is factored). The polarisation identity of a
symmetric bilinear form then gives

    C(q, dq) dqr = B(dq, dqr) = 1/2 [h(dq + dqr) - h(dq) - h(dqr)]

(e.g. Siciliano et al., *Robotics: Modelling, Planning and Control*, Sec. 7.1.3, for the
Christoffel form; the identity is the polarisation of a quadratic form). Each ``h`` is a column
block of Pinocchio's regressor, ``Y(q, v, 0) - Y(q, 0, 0)``, so

    Y1 = Y(q, 0, ddqr) + 1/2 [Y(q, dq + dqr, 0) - Y(q, dq, 0) - Y(q, dqr, 0) + Y(q, 0, 0)]
    Y2 = Y(q, 0, x) - Y(q, 0, 0)                              (M is linear in Pi: M(q, dPi) x = Y2 dPi)

**Base parameters.** Many entries of ``Pi`` never act on the joints (a planar arm's Ixx) or act only
in fixed combinations. Stacking Y at random states and taking a rank-revealing (column-pivoted) QR
splits the columns into independent ones ``b`` and dependent ones ``d`` with ``Y_d = Y_b K``; the
model's parameters are then ``phi = Pi_b + K Pi_d`` (:attr:`URDFModel.combinations` says which
combination each one is) and its regressors are ``Y_b``.

**Time-varying parameters.** ``bodies = {link: name}`` makes the mass of a URDF link a physical
parameter ``name`` whose inertia and centre of mass scale with it (a payload fixed to a link, or a
moving link's own mass and inertia): ``Pi(t) = Pi_0 + sum_b m_b(t) u_b`` with ``u_b`` the link's
nominal dynamic parameters per kg, placed in its joint's frame, so ``phi(t) = phi0 + phi_B m(t)``
(``phi0``, ``phi_B``, :meth:`URDFModel.parameters_of`, :attr:`URDFModel.varying`).

The model follows the contract of :mod:`tvadapt.models._base` but its functions call Pinocchio, so
it is not numba-compiled: it runs in tvadapt's uncompiled (Python) loop.

The file is read and checked by :func:`tvadapt.models._urdf_check.checked_root` before Pinocchio parses it: a URDF
that cannot be a physical serial robot (a negative mass, an inertia that is not positive definite, a kinematic loop,
a duplicated name, ...) is a one-line :class:`~tvadapt.ScenarioError`, never a model or a crash.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._errors import ScenarioError
from ..assets import asset_path
from ._base import MechanicalModel
from ._urdf_check import checked_root

DYN = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")  # Pinocchio's order


def _pin():
    try:
        import pinocchio
    except ImportError:
        raise ImportError("tvadapt.models._urdf needs Pinocchio: pip install 'tvadapt[urdf]'") from None
    return pinocchio


def _link_inertial(root, link: str, pin):
    """The <inertial> of URDF link ``link`` as a pinocchio.Inertia in the link's frame."""
    for el in root.iter("link"):
        if el.get("name") == link:
            inert = el.find("inertial")
            if inert is None:
                raise ScenarioError(f"bodies.{link}: the URDF link has no <inertial>")
            mass = float(inert.find("mass").get("value"))
            org = inert.find("origin")
            xyz = np.fromstring(org.get("xyz", "0 0 0"), sep=" ") if org is not None else np.zeros(3)
            rpy = np.fromstring(org.get("rpy", "0 0 0"), sep=" ") if org is not None else np.zeros(3)
            i = inert.find("inertia")
            g = {k: float(i.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
            Ic = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]])
            R = pin.rpy.rpyToMatrix(rpy)
            return mass, pin.SE3(R, xyz).act(pin.Inertia(mass, np.zeros(3), Ic))
    raise ScenarioError(f"bodies.{link}: no link of that name in the URDF")


class URDFModel(MechanicalModel):
    """A robot from a URDF as a tvadapt model whose parameters ``phi`` are its base parameters.

    ``bodies`` maps URDF link names to the physical parameters that are their masses (time-varying
    in a scenario). ``samples`` random states decide the base parameters (rank tolerance ``tol``
    relative to the largest pivot).
    """

    def __init__(self, urdf, bodies: dict[str, str] | None = None, samples: int = 60, seed: int = 0,
                 tol: float = 1e-9, name: str | None = None):
        pin = _pin()
        self.path = asset_path(urdf, "urdf", "urdf")
        root = checked_root(self.path)  # before Pinocchio: physical, unique names, one tree, no loop (it crashes on one)
        self.pin_model = pin.buildModelFromUrdf(str(self.path))
        self.data = self.pin_model.createData()
        pm = self.pin_model
        if pm.nq != pm.nv:
            raise ScenarioError("urdf: only joints with nq == nv (revolute, prismatic) are supported; "
                                "write 'continuous' joints as 'revolute' with wide limits")
        self.n = pm.nv
        self.name = name or f"urdf:{Path(self.path).stem}"
        self.joint_names = tuple(pm.names[j] for j in range(1, pm.njoints))
        self.full_names = tuple(f"{p}[{jn}]" for jn in self.joint_names for p in DYN)
        Pi = np.concatenate([pm.inertias[j].toDynamicParameters() for j in range(1, pm.njoints)])
        # time-varying bodies: Pi = Pi0 + U m
        bodies = dict(bodies or {})
        self.physical_names = tuple(bodies.values())
        self.physical_minimum = dict.fromkeys(self.physical_names, 0.0)  # masses (checked along a scenario's run)
        U = np.zeros((Pi.shape[0], len(bodies)))
        nominal = np.zeros(len(bodies))
        for b, (link, _pname) in enumerate(bodies.items()):
            if not pm.existFrame(link):
                raise ScenarioError(f"bodies.{link}: no link of that name in the URDF")
            frame = pm.frames[pm.getFrameId(link)]
            mass, inertia = _link_inertial(root, link, pin)
            if not mass > 0:
                raise ScenarioError(f"bodies.{link}: the URDF link's nominal mass must be > 0 (it sets the inertia per kg)")
            j = frame.parentJoint
            U[10 * (j - 1): 10 * j, b] = frame.placement.act(inertia).toDynamicParameters() / mass
            nominal[b] = mass
        self.Pi_nominal = Pi
        self.physical_nominal = nominal
        self.Pi0 = Pi - U @ nominal
        self.U = U
        self._reduce(samples, seed, tol)

    # -- base parameters --------------------------------------------------------------------
    def _reduce(self, samples: int, seed: int, tol: float) -> None:
        from scipy.linalg import qr

        rng = np.random.default_rng(seed)
        n = self.n
        W = np.vstack([self._Y(rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), rng.normal(size=n)) for _ in range(samples)])
        _, R, piv = qr(W, mode="economic", pivoting=True)
        d = np.abs(np.diag(R))
        rank = int(np.sum(d > tol * d[0]))
        ib = np.sort(piv[:rank])
        idep = np.setdiff1d(np.arange(W.shape[1]), ib)
        K, *_ = np.linalg.lstsq(W[:, ib], W[:, idep], rcond=None)  # Y_d = Y_b K on every sample
        K[np.abs(K) < 1e-10] = 0.0
        resid = np.abs(W[:, idep] - W[:, ib] @ K).max() if idep.size else 0.0
        if resid > 1e-8 * max(1.0, np.abs(W).max()):  # pragma: no cover - a rank decision that failed
            raise RuntimeError(f"base-parameter reduction failed (residual {resid:.3g}); try another tol")
        self.base_columns = ib
        self.dependent_columns = idep
        self.K = K
        T = np.zeros((rank, W.shape[1]))  # phi = T Pi
        T[np.arange(rank), ib] = 1.0
        T[:, idep] = K
        self.T = T
        self.parameter_names = tuple(f"b{k + 1}" for k in range(rank))
        self.phi0 = T @ self.Pi0
        self.phi_B = T @ self.U  # phi = phi0 + phi_B m (the names tvadapt.models.symbolic's models use)
        self.varying = tuple(self.parameter_names[k] for k in range(rank) if np.any(self.phi_B[k] != 0.0))
        self.combinations = {self.parameter_names[k]: self._describe(k) for k in range(rank)}

    def _describe(self, k: int) -> str:
        terms = []
        for c, coef in zip(np.flatnonzero(self.T[k]), self.T[k][self.T[k] != 0.0], strict=True):
            terms.append(self.full_names[c] if coef == 1.0 else f"{coef:.6g} {self.full_names[c]}")
        return " + ".join(terms)

    def parameters_of(self, physical=None) -> np.ndarray:
        """phi for the physical parameters (the masses of ``bodies``, in that order; default nominal)."""
        m = self.physical_nominal if physical is None else np.asarray(physical, float)
        return self.phi0 + self.phi_B @ m

    def parameter_rates_of(self, physical_rate) -> np.ndarray:
        """dphi/dt for the rates of the physical parameters (phi is affine in them)."""
        return self.phi_B @ np.asarray(physical_rate, float)

    def dynamic_parameters_of(self, physical=None) -> np.ndarray:
        """Pi, the stacked Pinocchio dynamic parameters, for the physical parameters."""
        m = self.physical_nominal if physical is None else np.asarray(physical, float)
        return self.Pi0 + self.U @ m

    # -- Pinocchio's regressor and its blocks ----------------------------------------------------
    def _Y(self, q, v, a) -> np.ndarray:
        pin = _pin()
        return np.array(pin.computeJointTorqueRegressor(self.pin_model, self.data, np.asarray(q, float),
                                                        np.asarray(v, float), np.asarray(a, float)))

    def _Yb(self, q, v, a) -> np.ndarray:
        return self._Y(q, v, a)[:, self.base_columns]

    # -- the model contract -------------------------------------------------------------------------
    def regressor(self, q, dq, dqr, ddqr):
        """Y1 with Y1 phi = M ddqr + C dqr + g (2), C the Christoffel one (module docstring)."""
        z = np.zeros(self.n)
        dq, dqr = np.asarray(dq, float), np.asarray(dqr, float)
        Yg = self._Yb(q, z, z)
        return self._Yb(q, z, ddqr) + 0.5 * (self._Yb(q, dq + dqr, z) - self._Yb(q, dq, z) - self._Yb(q, dqr, z) + Yg)

    def inertia_regressor(self, q, x):
        """Y2 with Y2 dphi = M(q, dphi) x (2)."""
        z = np.zeros(self.n)
        return self._Yb(q, z, x) - self._Yb(q, z, z)

    def mass_matrix(self, q, phi):
        z = np.zeros(self.n)
        Yg = self._Yb(q, z, z)
        eye = np.eye(self.n)
        return np.column_stack([(self._Yb(q, z, eye[j]) - Yg) @ phi for j in range(self.n)])

    def coriolis_matrix(self, q, dq, phi):
        """C(q, dq) with columns C e_j = 1/2 [h(dq + e_j) - h(dq) - h(e_j)]."""
        z = np.zeros(self.n)
        dq = np.asarray(dq, float)
        Yg = self._Yb(q, z, z) @ phi

        def h(v):
            return self._Yb(q, v, z) @ phi - Yg

        hdq = h(dq)
        eye = np.eye(self.n)
        return np.column_stack([0.5 * (h(dq + eye[j]) - hdq - h(eye[j])) for j in range(self.n)])

    def gravity(self, q, phi):
        z = np.zeros(self.n)
        return self._Yb(q, z, z) @ phi

    # -- Pinocchio's own algorithms, for the physical parameters (the independent reference) ----------
    def pinocchio_terms(self, q, dq, physical=None):
        """(M, C, g) from Pinocchio's CRBA, Coriolis matrix and generalised gravity at the physical parameters."""
        pin = _pin()
        model = self.pin_model.copy()
        Pi = self.dynamic_parameters_of(physical)
        for j in range(1, model.njoints):
            model.inertias[j] = pin.Inertia.FromDynamicParameters(Pi[10 * (j - 1): 10 * j])
        data = model.createData()
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        M = np.array(pin.crba(model, data, q))
        M = np.triu(M) + np.triu(M, 1).T  # CRBA fills the upper triangle
        C = np.array(pin.computeCoriolisMatrix(model, data, q, dq))
        g = np.array(pin.computeGeneralizedGravity(model, data, q))
        return M, C, g

    @property
    def friction(self) -> np.ndarray:
        """[fv.., fc..] from the URDF's <dynamics damping friction>."""
        return np.concatenate([np.array(self.pin_model.damping), np.array(self.pin_model.friction)])

    @property
    def torque_limit(self) -> np.ndarray:
        """Each joint's torque limit (N m), the URDF's ``<limit effort>`` as Pinocchio reads it."""
        return np.array(self.pin_model.effortLimit)


def load(urdf, bodies: dict[str, str] | None = None, **kw) -> URDFModel:
    """A :class:`URDFModel` from a URDF path or a shipped asset name (``"filling-arm"``)."""
    return URDFModel(urdf, bodies, **kw)

__all__ = ["load", "URDFModel"]
