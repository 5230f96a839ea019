"""A serial arm from its URDF as a tvadapt model: read with the standard library, computed by the recursive regressor.

``chain_model(urdf)`` reads the URDF's links and joints (:mod:`xml.etree.ElementTree`; meshes, visuals and collisions
ignored), folds every fixed joint (and every joint named in ``locked``, at its given position) into its parent body,
checks that the moving joints form one serial chain from the root, and returns a :class:`ChainModel`: the model
contract of :mod:`tvadapt.models._base` over the robot's base parameters, evaluated by
:mod:`tvadapt.models._recursive` with the robot as data. Nothing is compiled per robot: the compiled recursion is
the same for every URDF (:mod:`tvadapt.engine._context`).

**Joints.** ``revolute`` and ``continuous`` (turning about the URDF axis), ``prismatic`` (sliding along it),
``fixed``; ``floating`` and ``planar`` are refused, as are ``mimic`` joints that are not locked. A joint's
``<limit effort lower upper velocity>`` and ``<dynamics damping friction>`` are read
(:attr:`ChainModel.torque_limit`, :attr:`ChainModel.position_limits`, :attr:`ChainModel.friction`).

**Parameters.** Each moving body i has ten inertial parameters about its joint frame's origin, in Pinocchio's order
``[m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` (names suffixed by the body's number: ``Izz3``), from the
``<inertial>`` of the links it carries. The base parameters are found by going through the 10 n columns of Y1
(stacked at random states) in order and keeping a column that the kept ones do not span (relative residual above
``1e-9``, by Gram-Schmidt twice); a dropped column is a fixed combination ``Y_d = Y_b K`` of kept ones, and is folded
into them, ``phi_b = Pi_b + K Pi_d``. A kept parameter that absorbed others is suffixed ``R``;
:attr:`ChainModel.combinations` says what each one is.

**Payload.** ``payload=Payload(link, com, inertia_per_kg)`` adds one parameter ``m_p``, the mass of a body fixed to
``link`` with its centre of mass at ``com`` (in that link's frame) and its inertia about the centre of mass
``m_p * inertia_per_kg``; its column ``Y1 u`` (``u`` its ten parameters per kg in its body's frame) is kept apart from
the base parameters and never folded (it varies in time; folding it would make many parameters vary where one
does). The plant's physical map is then ``phi = phi0 + B m_p`` (:attr:`phi0`, :attr:`phi_B`, ``physical_names``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._errors import ScenarioError
from . import _recursive as recursive
from ._base import MechanicalModel
from ._urdf_check import checked_root, inertia_per_kg_problem

DYN = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
MOVING = ("revolute", "continuous", "prismatic")
GRAVITY = (0.0, 0.0, -9.81)


@dataclass(frozen=True)
class Payload:
    """A body of mass ``m_p`` fixed to URDF link ``link``: centre of mass ``com`` (m, in the link's frame) and
    inertia about it ``m_p * inertia_per_kg`` (3x3, or 3 diagonal entries, m^2)."""
    link: str
    com: tuple = (0.0, 0.0, 0.0)
    inertia_per_kg: tuple = (0.0, 0.0, 0.0)
    name: str = "m_p"


@dataclass
class Joint:
    name: str
    type: str
    parent: str
    child: str
    T: np.ndarray  # the joint frame in the parent link's frame (4x4)
    axis: np.ndarray
    effort: float = float("inf")
    lower: float = -float("inf")
    upper: float = float("inf")
    velocity: float = float("inf")
    damping: float = 0.0
    friction: float = 0.0
    mimic: bool = False


@dataclass
class Inertial:
    mass: float
    com: np.ndarray  # in the link's frame
    inertia: np.ndarray  # about the centre of mass, in the link's frame (3x3)


@dataclass
class Chain:
    """A URDF reduced to a serial chain: per moving joint its placement in the parent body, axis, type, the
    ten parameters of the body it moves, and its limits."""
    robot: str
    joints: list
    R: np.ndarray  # (n, 3, 3)
    p: np.ndarray  # (n, 3)
    axis: np.ndarray  # (n, 3)
    kind: np.ndarray  # (n,) recursive.REVOLUTE / PRISMATIC
    Pi: np.ndarray  # (10 n,)
    body_links: list = field(default_factory=list)  # the URDF links each body carries, with their frames in it
    base_links: list = field(default_factory=list)
    locked: dict = field(default_factory=dict)  # the joints held fixed, at their positions

    @property
    def n(self) -> int:
        return len(self.joints)


# --------------------------------------------------------------------------------------------
# reading the URDF
# --------------------------------------------------------------------------------------------

def rpy_matrix(rpy) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _vec(el, key, default, what):
    text = el.get(key) if el is not None else None
    if text is None:
        return np.array(default, float)
    try:
        v = np.array([float(x) for x in text.split()])
    except ValueError:
        raise ScenarioError(f"urdf: {what} {key}={text!r} is not three numbers") from None
    if v.shape != (3,):
        raise ScenarioError(f"urdf: {what} {key}={text!r} is not three numbers")
    return v


def _transform(origin, what) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(_vec(origin, "rpy", (0, 0, 0), what))
    T[:3, 3] = _vec(origin, "xyz", (0, 0, 0), what)
    return T


def _num(el, key, default, what):
    if el is None or el.get(key) is None:
        return default
    try:
        return float(el.get(key))
    except ValueError:
        raise ScenarioError(f"urdf: {what} {key}={el.get(key)!r} is not a number") from None


def read_urdf(path) -> tuple[str, dict, list]:
    """(robot name, {link: Inertial or None}, [Joint]) from a URDF file (the standard library's XML parser), after
    :func:`tvadapt.models._urdf_check.checked_root` has refused anything that cannot be a physical serial robot."""
    root = checked_root(path)  # read safely; physical, unique names, one tree (tvadapt.models._urdf_check)
    links: dict[str | None, Inertial | None] = {}
    for el in root.findall("link"):
        name = el.get("name")
        inert = el.find("inertial")
        if inert is None:
            links[name] = None
            continue
        what = f"link {name!r} <inertial>"
        mass = _num(inert.find("mass"), "value", 0.0, what)
        org = inert.find("origin")
        R = rpy_matrix(_vec(org, "rpy", (0, 0, 0), what))
        i = inert.find("inertia")
        g = {k: _num(i, k, 0.0, what) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        Ic = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]])
        links[name] = Inertial(mass, _vec(org, "xyz", (0, 0, 0), what), R @ Ic @ R.T)
    joints = []
    for el in root.findall("joint"):
        name, kind = el.get("name"), el.get("type")
        what = f"joint {name!r}"
        if kind not in MOVING + ("fixed",):
            raise ScenarioError(f"urdf: {what} has type {kind!r}; allowed: revolute, continuous, prismatic, fixed")
        parent, child = el.find("parent"), el.find("child")
        if parent is None or child is None:
            raise ScenarioError(f"urdf: {what} needs <parent link> and <child link>")
        axis = _vec(el.find("axis"), "xyz", (1, 0, 0), what + " <axis>")
        if kind in MOVING:
            big = float(np.abs(axis).max())
            if not big > 0:
                raise ScenarioError(f"urdf: {what} <axis> must be nonzero")
            axis = axis / big  # first to the largest entry: (1e300, 1e300, 0) is a direction, its square overflows
            axis = axis / float(np.sqrt(axis @ axis))
        lim, dyn = el.find("limit"), el.find("dynamics")
        j = Joint(name, kind, parent.get("link"), child.get("link"),  # type: ignore[arg-type]  # a link left out is None: named below
                  _transform(el.find("origin"), what), axis, mimic=el.find("mimic") is not None)
        if kind in MOVING:
            j.effort = _num(lim, "effort", j.effort, what + " <limit>")
            j.velocity = _num(lim, "velocity", j.velocity, what + " <limit>")
            if kind != "continuous":
                j.lower = _num(lim, "lower", j.lower, what + " <limit>")
                j.upper = _num(lim, "upper", j.upper, what + " <limit>")
            j.damping = _num(dyn, "damping", 0.0, what + " <dynamics>")
            j.friction = _num(dyn, "friction", 0.0, what + " <dynamics>")
        joints.append(j)
    for j in joints:
        for end in (j.parent, j.child):
            if end not in links:
                raise ScenarioError(f"urdf: joint {j.name!r} names link {end!r}, which the URDF does not define")
    return root.get("name", Path(str(path)).stem), links, joints


def _joint_motion(kind: str, axis: np.ndarray, value) -> np.ndarray:
    """The joint's motion (4x4) at ``value``; ``value`` of shape (k,) gives (k, 4, 4)."""
    v = np.asarray(value, float)
    T = np.broadcast_to(np.eye(4), v.shape + (4, 4)).copy()
    if kind == "prismatic":
        T[..., :3, 3] = v[..., None] * axis
    else:  # Rodrigues
        a = axis
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        T[..., :3, :3] = np.eye(3) + np.sin(v)[..., None, None] * K + (1 - np.cos(v))[..., None, None] * (K @ K)
    return T


def link_parameters(inertial: Inertial | None, T: np.ndarray) -> np.ndarray:
    """A link's ten parameters about the origin of a frame in which the link's frame is T (4x4)."""
    if inertial is None or inertial.mass == 0.0 and not np.any(inertial.inertia):
        return np.zeros(10)
    R, p = T[:3, :3], T[:3, 3]
    m = inertial.mass
    c = R @ inertial.com + p
    Ic = R @ inertial.inertia @ R.T
    Io = Ic + m * (float(c @ c) * np.eye(3) - np.outer(c, c))
    return np.array([m, m * c[0], m * c[1], m * c[2], Io[0, 0], Io[0, 1], Io[1, 1], Io[0, 2], Io[1, 2], Io[2, 2]])


def read_chain(path, locked: dict | None = None, gravity=GRAVITY) -> Chain:
    """The URDF at ``path`` as a serial chain, with the joints in ``locked`` ({name: position}) held fixed."""
    robot, links, joints = read_urdf(path)
    locked = dict(locked or {})
    by_name = {j.name: j for j in joints}
    for name in locked:
        if name not in by_name:
            raise ScenarioError(f"urdf: locked joint {name!r} is not a joint of {robot!r}; "
                                f"its joints are {[j.name for j in joints]}")
    children: dict = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j)
    roots = [name for name in links if name not in {j.child for j in joints}]
    if len(roots) != 1:
        raise ScenarioError(f"urdf: {robot!r} must have one root link, has {roots}")

    def moves(j):
        return j.type in MOVING and j.name not in locked

    # walk each body's rigid part (its links joined by fixed or locked joints), collecting the moving joints below it
    order: list = []
    body_links: list = []
    base_links: list = []

    def rigid(link, T, acc, below):
        """Depth first, in the file's order, with an explicit stack (a chain of thousands of fixed joints needs no
        recursion; the URDF is a tree, checked by checked_root, so the walk ends)."""
        acc.append((link, T))
        stack = [(T, iter(children.get(link, [])))]
        while stack:
            T, rest = stack[-1]
            j = next(rest, None)
            if j is None:
                stack.pop()
            elif moves(j):
                below.append((j, T))
            else:
                motion = _joint_motion(j.type, j.axis, float(locked.get(j.name, 0.0))) if j.type in MOVING else np.eye(4)
                Tc = T @ j.T @ motion
                acc.append((j.child, Tc))
                stack.append((Tc, iter(children.get(j.child, []))))

    below: list = []
    rigid(roots[0], np.eye(4), base_links, below)
    while below:
        if len(below) > 1:
            raise ScenarioError(f"urdf: {robot!r} is not a serial chain: joints {[j.name for j, _ in below]} move "
                                "the same body; lock all but one branch (locked = {joint: position})")
        j, Tparent = below[0]
        if j.mimic:
            raise ScenarioError(f"urdf: joint {j.name!r} is a mimic joint; lock it (locked = {{{j.name!r}: 0.0}})")
        acc: list = []
        below = []
        rigid(j.child, np.eye(4), acc, below)
        order.append((j, Tparent @ j.T))
        body_links.append(acc)
    if not order:
        raise ScenarioError(f"urdf: {robot!r} has no moving joint")
    n = len(order)
    Pi = np.zeros(10 * n)
    for i, acc in enumerate(body_links):
        for link, T in acc:
            Pi[10 * i: 10 * i + 10] += link_parameters(links[link], T)
    return Chain(robot=robot, joints=[j for j, _ in order], R=np.array([T[:3, :3] for _, T in order]),
                 p=np.array([T[:3, 3] for _, T in order]), axis=np.array([j.axis for j, _ in order]),
                 kind=np.array([recursive.PRISMATIC if j.type == "prismatic" else recursive.REVOLUTE for j, _ in order]),
                 Pi=Pi, body_links=body_links, base_links=base_links, locked=locked)


# --------------------------------------------------------------------------------------------
# base parameters
# --------------------------------------------------------------------------------------------

def base_columns(W: np.ndarray, tol: float = 1e-9):
    """Go through W's columns in order; keep one that the kept ones do not span (relative residual > tol).

    Returns (kept, dropped, K) with ``W[:, dropped] = W[:, kept] K`` (least squares, checked), and the columns that
    are zero (the parameter does not act)."""
    scale = np.sqrt((W * W).sum(axis=0))
    big = scale.max()
    Q = np.zeros((W.shape[0], 0))
    kept_c: list[int] = []
    dropped_c: list[int] = []
    zero: list[int] = []
    for c in range(W.shape[1]):
        w = W[:, c]
        if scale[c] <= 1e-12 * big:
            dropped_c.append(c)
            zero.append(c)
            continue
        r = w - Q @ (Q.T @ w)
        r = r - Q @ (Q.T @ r)  # twice is enough (Kahan-Parlett)
        if np.sqrt(r @ r) > tol * scale[c]:
            kept_c.append(c)
            Q = np.column_stack([Q, r / np.sqrt(r @ r)])
        else:
            dropped_c.append(c)
    kept, dropped = np.array(kept_c, int), np.array(dropped_c, int)
    K = np.linalg.lstsq(W[:, kept], W[:, dropped], rcond=None)[0] if dropped.size else np.zeros((kept.size, 0))
    K[np.abs(K) < 1e-10 * max(1.0, np.abs(K).max(initial=0.0))] = 0.0
    if dropped.size:
        resid = np.abs(W[:, dropped] - W[:, kept] @ K).max()
        if resid > 1e-8 * np.abs(W).max():  # pragma: no cover - a rank decision that failed
            raise RuntimeError(f"base parameters: the reduction failed (residual {resid:.3g}); try another tol")
    return kept, dropped, K, zero


# --------------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------------

class ChainModel(MechanicalModel):
    """A serial chain from a URDF as a model over its base parameters (and a payload's mass, if given).

    The five functions are those of :mod:`tvadapt.models._recursive` on ``context``, compiled (numba, once per
    installation for every robot) when numba is importable and ``TVADAPT_NO_COMPILE`` is unset, else run by Python.
    """

    context_module = "tvadapt.models._recursive"

    def __init__(self, chain: Chain, name: str, payload: Payload | None = None, gravity=GRAVITY, samples: int = 40,
                 seed: int = 0, tol: float = 1e-9, source: str = ""):
        self.chain = chain
        self.name = name
        self.source = source
        n = chain.n
        self.n = n
        self.gravity_vector = np.asarray(gravity, float)
        self.joint_names = tuple(j.name for j in chain.joints)
        self.full_names = tuple(f"{p}{i + 1}" for i in range(n) for p in DYN)
        self.Pi = chain.Pi.copy()
        # the full regressor's columns at random states decide the base parameters
        full = self._context([(k, k, 1.0) for k in range(10 * n)], 10 * n)
        rng = np.random.default_rng(seed)
        rows = []
        lo = np.array([max(j.lower, -np.pi) for j in chain.joints])
        hi = np.array([min(j.upper, np.pi) for j in chain.joints])
        Y = np.empty((n, 10 * n))
        for _ in range(samples):
            recursive.regressor_into(full, rng.uniform(lo, hi), rng.normal(size=n), rng.normal(size=n),
                                     rng.normal(size=n), Y)
            rows.append(Y.copy())
        W = np.vstack(rows)
        kept, dropped, K, zero = base_columns(W, tol)
        self.base_columns, self.dependent_columns, self.K = kept, dropped, K
        rb = kept.size
        T = np.zeros((rb, 10 * n))  # phi_base = T Pi
        T[np.arange(rb), kept] = 1.0
        T[:, dropped] = K
        self.T = T
        names = [self.full_names[c] + ("R" if np.any(K[k] != 0.0) else "") for k, c in enumerate(kept)]
        self.combinations = {nm: self._describe(T[k]) for k, nm in enumerate(names)}
        self.notes = tuple(f"{self.full_names[c]} ({self._joint_param(c)}) does not appear in the dynamics" for c in zero)
        triples = [(int(c), k, 1.0) for k, c in enumerate(kept)]
        phi0 = T @ self.Pi
        self.payload = payload
        if payload is not None:
            u = self.payload_parameters(payload)
            names.append(payload.name)
            triples += [(int(f), rb, float(u[f])) for f in np.flatnonzero(u)]
            phi0 = np.append(phi0, 0.0)
            self.combinations[payload.name] = f"the mass of the payload on {payload.link!r} (kept apart: it varies)"
            self.notes += (f"the column of {payload.name} lies in the span of the base parameters' (the payload is a "
                           "rigid body on the last links); the split between them is not identifiable",)
            self.physical_names: tuple[str, ...] = (payload.name,)
            self.physical_minimum: dict[str, float] = {payload.name: 0.0}  # a mass (checked along a scenario's run)
            self.phi_B = np.zeros((len(names), 1))
            self.phi_B[-1, 0] = 1.0
        else:
            self.physical_names = ()
            self.physical_minimum = {}
            self.phi_B = np.zeros((len(names), 0))
        self.parameter_names = tuple(names)
        self.phi0 = phi0
        self.context = self._context(triples, len(names))
        self._into = None

    # -- construction helpers -------------------------------------------------------------------
    def _context(self, triples, m):
        c = self.chain
        return recursive.make_context(c.kind, c.axis, c.R, c.p, self.gravity_vector, triples, m)

    def _joint_param(self, c: int) -> str:
        return f"{DYN[c % 10]}[{self.joint_names[c // 10]}]"

    def _describe(self, row) -> str:
        terms = []
        for c in np.flatnonzero(row):
            coef = row[c]
            terms.append(self._joint_param(int(c)) if coef == 1.0 else f"{coef:.6g}*{self._joint_param(int(c))}")
        return " + ".join(terms).replace("+ -", "- ")

    def payload_parameters(self, payload: Payload) -> np.ndarray:
        """The payload's ten parameters per kg, in the full vector's coordinates (the body carrying its link)."""
        for i, acc in enumerate(self.chain.body_links):
            for link, T in acc:
                if link == payload.link:
                    J = np.asarray(payload.inertia_per_kg, float)
                    J = np.diag(J) if J.shape == (3,) else J
                    if J.shape != (3, 3):
                        raise ScenarioError("payload.inertia_per_kg: three diagonal entries or a 3x3 matrix")
                    problem = inertia_per_kg_problem(payload.com, J)
                    if problem is not None:
                        raise ScenarioError(f"{problem} (the payload on {payload.link!r})")
                    u = np.zeros(10 * self.n)
                    u[10 * i: 10 * i + 10] = link_parameters(Inertial(1.0, np.asarray(payload.com, float), J), T)
                    return u
        links = [link for acc in self.chain.body_links for link, _ in acc]
        raise ScenarioError(f"payload.link: {payload.link!r} is not a link the chain moves; its links are {links}")

    # -- the physical map ----------------------------------------------------------------------
    def parameters_of(self, physical=None) -> np.ndarray:
        """phi for the payload's mass (default 0: no payload)."""
        p = np.zeros(len(self.physical_names)) if physical is None else np.asarray(physical, float)
        return self.phi0 + self.phi_B @ p

    def full_parameters_of(self, physical=None) -> np.ndarray:
        """Pi, the 10 n parameters of the bodies, payload included."""
        Pi = self.Pi.copy()
        if self.payload is not None and physical is not None:
            Pi += self.payload_parameters(self.payload) * float(np.asarray(physical, float)[0])
        return Pi

    # -- limits and friction from the URDF -------------------------------------------------------
    @property
    def torque_limit(self) -> np.ndarray:
        """Each joint's torque limit (N m), the URDF's ``<limit effort>``."""
        return np.array([j.effort for j in self.chain.joints])

    @property
    def position_limits(self) -> np.ndarray:
        """Each joint's ``[lower, upper]`` position (rad), the URDF's ``<limit lower upper>``; shape (n, 2)."""
        return np.array([[j.lower, j.upper] for j in self.chain.joints])

    @property
    def velocity_limit(self) -> np.ndarray:
        """Each joint's velocity limit (rad/s), the URDF's ``<limit velocity>``."""
        return np.array([j.velocity for j in self.chain.joints])

    @property
    def friction(self) -> np.ndarray:
        """[fv.., fc..] from the URDF's <dynamics damping friction>."""
        return np.array([j.damping for j in self.chain.joints] + [j.friction for j in self.chain.joints])

    # -- the model contract ------------------------------------------------------------------------
    def _functions(self):
        if self._into is None:
            from ..engine._context import model_into
            self._into = model_into(self)
        return self._into

    def mass_matrix(self, q, phi):
        out = np.empty((self.n, self.n))
        self._functions()["mass_matrix"](_f(q), _f(phi), out)
        return out

    def coriolis_matrix(self, q, dq, phi):
        out = np.empty((self.n, self.n))
        self._functions()["coriolis_matrix"](_f(q), _f(dq), _f(phi), out)
        return out

    def gravity(self, q, phi):
        out = np.empty(self.n)
        self._functions()["gravity"](_f(q), _f(phi), out)
        return out

    def regressor(self, q, dq, dqr, ddqr):
        out = np.empty((self.n, self.m))
        self._functions()["regressor"](_f(q), _f(dq), _f(dqr), _f(ddqr), out)
        return out

    def inertia_regressor(self, q, x):
        out = np.empty((self.n, self.m))
        self._functions()["inertia_regressor"](_f(q), _f(x), out)
        return out

    def link_position(self, q, link: str) -> np.ndarray:
        """The origin of URDF link ``link`` in the base frame at ``q`` (m); ``q`` may be (k, n) for k states."""
        q = np.asarray(q, float)
        Q = q.reshape(-1, self.n)
        for i, acc in enumerate(self.chain.body_links):
            for name, Tl in acc:
                if name == link:
                    T = self._frames(Q, i + 1)[i]
                    out = np.einsum("kij,j->ki", T[:, :3, :], Tl[:, 3])
                    return out.reshape(q.shape[:-1] + (3,))
        raise ScenarioError(f"link {link!r} is not a link the chain moves; allowed: {', '.join(self.link_names)}")

    @property
    def link_names(self) -> list[str]:
        """The URDF links the chain moves (those :meth:`link_position` knows)."""
        return [name for acc in self.chain.body_links for name, _ in acc]

    def _frames(self, Q: np.ndarray, bodies: int) -> list:
        """The first ``bodies`` bodies' frames in the base frame at each row of ``Q`` (k, n): (k, 4, 4) each."""
        c = self.chain
        T, out = np.eye(4), []
        for i in range(bodies):
            Ti = np.eye(4)
            Ti[:3, :3], Ti[:3, 3] = c.R[i], c.p[i]
            T = T @ Ti @ _joint_motion("prismatic" if c.kind[i] == recursive.PRISMATIC else "revolute",
                                       np.asarray(c.axis[i], float), Q[:, i])
            out.append(T)
        return out

    def body_transforms(self, q) -> list:
        """Each body's frame in the base frame at ``q`` (4x4 each)."""
        return [T[0] for T in self._frames(np.asarray(q, float).reshape(1, self.n), self.n)]

    def potential_energy(self, q, phi):
        """V with g = dV/dq, up to a constant: ``-g . sum_i h_i`` over the bodies' first moments (the base parameters'
        Pi = G phi, whose dropped parts are constants of V)."""
        recursive.scatter_parameters(self.context, _f(phi))
        o = int(self.context[recursive.H_PI])
        Pi = self.context[o: o + 10 * self.n].copy()
        V = 0.0
        for i, T in enumerate(self.body_transforms(q)):
            h = T[:3, :3] @ Pi[10 * i + 1: 10 * i + 4] + Pi[10 * i] * T[:3, 3]
            V -= float(self.gravity_vector @ h)
        return V


def _f(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=float)


def chain_model(urdf, name: str | None = None, locked: dict | None = None, payload: Payload | None = None,
                gravity=GRAVITY, **kw) -> ChainModel:
    """A :class:`ChainModel` from the URDF at ``urdf`` (a path)."""
    chain = read_chain(urdf, locked, gravity)
    return ChainModel(chain, name or f"urdf:{chain.robot}", payload, gravity, source=str(urdf), **kw)


# --------------------------------------------------------------------------------------------
# robots of the example-robot-data package (the `urdf` extra); tvadapt ships no copy of their files
# --------------------------------------------------------------------------------------------

def example_robot_path(relpath: str) -> Path:
    """The path of a URDF in the ``example-robot-data`` package, e.g. ``"panda_description/urdf/panda.urdf"``."""
    import importlib.metadata as md
    try:
        dist = md.distribution("example-robot-data")
    except md.PackageNotFoundError:
        raise ScenarioError("the robot's URDF comes from the example-robot-data package: "
                            "pip install 'tvadapt[urdf]' (or pip install example-robot-data)") from None
    path = Path(str(dist.locate_file(f"cmeel.prefix/share/example-robot-data/robots/{relpath}")))
    if not path.is_file():
        raise ScenarioError(f"example-robot-data {dist.version} has no {relpath}")
    return path


PANDA_URDF = "panda_description/urdf/panda.urdf"
PANDA_FINGERS = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}


def panda(payload: Payload | None = None, name: str = "panda", **kw) -> ChainModel:
    """The Franka Emika Panda of example-robot-data: its seven arm joints, the fingers locked (closed)."""
    return chain_model(example_robot_path(PANDA_URDF), name=name, locked=PANDA_FINGERS, payload=payload, **kw)


# the object the Panda of `panda-pick-place` grasps: a 0.10 x 0.08 x 0.06 m box held at the hand's tool centre point
# with its centre of mass offset 3 cm sideways, 2 cm across and 4 cm along the fingers (inertia of a uniform box, per kg)
PANDA_PAYLOAD = Payload("panda_hand_tcp", com=(0.03, -0.02, 0.04),
                        inertia_per_kg=((0.08**2 + 0.06**2) / 12, (0.10**2 + 0.06**2) / 12, (0.10**2 + 0.08**2) / 12))


def panda_with_payload() -> ChainModel:
    """The model ``panda``: :func:`panda` with :data:`PANDA_PAYLOAD` (phi = 43 base parameters and m_p)."""
    return panda(payload=PANDA_PAYLOAD)


__all__ = ["Payload", "ChainModel", "chain_model", "read_chain", "panda", "panda_with_payload", "PANDA_PAYLOAD",
           "PANDA_FINGERS"]
