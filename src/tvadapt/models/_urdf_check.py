"""A URDF read safely and refused unless it can be a physical serial robot, before any model is built from it.

Both URDF paths (:func:`tvadapt.models._urdf_chain.chain_model` and :func:`tvadapt.models._urdf.load`, the latter
before Pinocchio sees the file) call :func:`checked_root`. It

* reads at most :data:`MAX_BYTES` of a regular file (a device or an endless input is refused, not read);
* refuses any XML entity declaration (an entity bomb, an external entity): nothing external is ever read, and an
  XML error is tvadapt's one-line :class:`~tvadapt.ScenarioError`, not the parser's exception;
* checks every number the dynamics use: finite (no ``nan``, ``inf``); origins within :data:`MAX_LENGTH`, masses
  and inertia entries within :data:`MAX_MASS` and :data:`MAX_INERTIA` (beyond them the dynamics' products
  overflow); masses > 0 (a link whose mass and inertia are all zero is a massless frame, as if it had no
  ``<inertial>``); the inertia about the centre of mass positive definite and its principal moments satisfying
  the triangle inequality ``I1 + I2 >= I3`` (to a relative :data:`TRIANGLE_TOL`); a moving joint's effort > 0,
  velocity > 0, ``lower <= upper``, damping and friction >= 0, its axis nonzero;
* checks the structure without recursion: link and joint names present and unique, every joint's links defined,
  each link the child of at most one joint, one root, every link reached from it (so no kinematic loop), at most
  :data:`MAX_ELEMENTS` links and joints.

Each refusal is one line naming the link or joint, the value and the rule; a list in a message is cut to
:data:`SHOWN` entries, so a file of 20,000 orphan links gets a readable line.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import xml.parsers.expat as expat
from pathlib import Path

import numpy as np

from .._errors import ScenarioError
from .._files import read_limited

MAX_BYTES = 64 * 2**20  # a robot's URDF is kilobytes (the Panda's 15 kB); meshes are separate files
MAX_ELEMENTS = 10_000  # links plus joints: a humanoid has a few hundred
SHOWN = 5  # entries of a list shown in a message
TRIANGLE_TOL = 1e-6  # relative to the largest principal moment: URDF inertias are printed to ~6 digits
MOVING = ("revolute", "continuous", "prismatic")
MAX_LENGTH = 1e3  # m: an origin's offset (a robot arm is metres long)
MAX_MASS = 1e6  # kg
MAX_INERTIA = 1e6  # kg m^2: a link's inertia entries


def shown(items, limit: int = SHOWN) -> str:
    """At most ``limit`` entries of ``items`` (their reprs), then how many more."""
    items = list(items)
    text = ", ".join(repr(x) for x in items[:limit])
    return text + (f" and {len(items) - limit} more" if len(items) > limit else "")


def _clip(text: str, limit: int = 200) -> str:
    return text if len(text) <= limit else text[:limit - 3] + "..."


def read_bytes(path, what: str = "urdf", limit: int | None = None) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` (default :data:`MAX_BYTES`; else a one-line ScenarioError)."""
    return read_limited(path, what, MAX_BYTES if limit is None else limit)


def _refuse_entities(data: bytes, path) -> None:
    """A first pass of expat that stops at any entity declaration (before the parser expands anything)."""
    p = expat.ParserCreate()
    p.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)

    def entity(name, *args):
        raise ScenarioError(f"urdf: {path}: declares the XML entity {name!r}; a URDF needs none "
                            "(refused, nothing was expanded or read from outside)")

    def external(*args):
        raise ScenarioError(f"urdf: {path}: refers to an external XML entity; refused (nothing was read from outside)")

    p.EntityDeclHandler = entity
    p.UnparsedEntityDeclHandler = entity
    p.ExternalEntityRefHandler = external
    try:
        p.Parse(data, True)
    except expat.ExpatError as exc:
        raise ScenarioError(f"urdf: {path}: not well-formed XML: {_clip(str(exc))}") from None


def parse(path, data: bytes | None = None) -> ET.Element:
    """The root element of the URDF at ``path`` (or its text ``data``, read elsewhere), read safely (module docstring)."""
    data = read_bytes(path) if data is None else data
    _refuse_entities(data, path)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:  # pragma: no cover - the first pass parses the same bytes
        raise ScenarioError(f"urdf: {path}: not well-formed XML: {_clip(str(exc))}") from None
    if root.tag != "robot":
        raise ScenarioError(f"urdf: {path}: the root element is <{_clip(str(root.tag), 60)}>, not <robot>")
    return root


# --------------------------------------------------------------------------------------------
# numbers
# --------------------------------------------------------------------------------------------

def _numbers(el, key: str, what: str, count: int | None = None) -> list[float] | None:
    if el is None or el.get(key) is None:
        return None
    text = el.get(key)
    try:
        v = [float(x) for x in text.split()]
    except ValueError:
        raise ScenarioError(f"urdf: {what} {key}={_clip(text, 60)!r} is not {'a number' if count == 1 else 'numbers'}") from None
    if count == 3 and len(v) != 3:
        raise ScenarioError(f"urdf: {what} {key}={_clip(text, 60)!r} is not three numbers (got {len(v)})")
    if count is not None and len(v) != count:
        raise ScenarioError(f"urdf: {what} {key}={_clip(text, 60)!r} must be {count} number(s), got {len(v)}")
    bad = [x for x in v if not math.isfinite(x)]
    if bad:
        raise ScenarioError(f"urdf: {what} {key}={_clip(text, 60)!r}: every number must be finite, got {bad[0]}")
    return v


def _number(el, key: str, what: str, most: float | None = None, unit: str = "") -> float | None:
    v = _numbers(el, key, what, 1)
    if v is not None and most is not None and abs(v[0]) > most:
        raise ScenarioError(f"urdf: {what} {key}={v[0]:g}: at most {most:g} {unit} in size (no robot arm is larger; "
                            "beyond it the dynamics' products overflow)")
    return None if v is None else v[0]


def _origin(el, what: str) -> None:
    org = el.find("origin")
    xyz = _numbers(org, "xyz", f"{what} <origin>", 3)
    if xyz is not None and max(abs(x) for x in xyz) > MAX_LENGTH:
        raise ScenarioError(f"urdf: {what} <origin> xyz={org.get('xyz')!r}: at most {MAX_LENGTH:g} m in size "
                            "(no robot arm is larger; beyond it the dynamics' products overflow)")
    _numbers(org, "rpy", f"{what} <origin>", 3)


def body_problem(mass: float, inertia: np.ndarray) -> str | None:
    """Why a body of ``mass`` with ``inertia`` (3x3, about its centre of mass) cannot be physical (None if it can).

    Mass > 0 and finite; the inertia finite, symmetric, positive definite, its principal moments satisfying the
    triangle inequality (each at most the sum of the other two, to a relative :data:`TRIANGLE_TOL`)."""
    if not (math.isfinite(mass) and mass > 0):
        return f"mass {mass:g} kg: must be > 0 and finite"
    J = np.asarray(inertia, float)
    if not np.all(np.isfinite(J)):
        return "inertia: every entry must be finite"
    if np.abs(J - J.T).max() > 1e-12 * max(np.abs(J).max(), 1e-300):
        return "inertia: must be symmetric"
    lam = np.linalg.eigvalsh(J)
    if not lam[0] > 0:
        return f"inertia about the centre of mass: must be positive definite, has principal moment {lam[0]:.6g} kg m^2"
    if lam[0] + lam[1] < lam[2] * (1 - TRIANGLE_TOL):
        return (f"inertia: principal moments {lam[0]:.6g}, {lam[1]:.6g}, {lam[2]:.6g} kg m^2 violate the triangle inequality "
                f"({lam[0]:.6g} + {lam[1]:.6g} < {lam[2]:.6g}; no body has them)")
    return None


def inertia_per_kg_problem(com, J) -> str | None:
    """Why a payload's centre of mass ``com`` (3) and inertia per kg ``J`` (3x3, about it) cannot be a body.

    ``J`` may be zero (a point mass); otherwise it must be positive semidefinite with principal moments satisfying the
    triangle inequality (a thin rod has one zero moment)."""
    com, J = np.asarray(com, float), np.asarray(J, float)
    if com.shape != (3,):
        return f"payload.com: three numbers (m), got shape {com.shape}"
    if not np.all(np.isfinite(com)):
        return "payload.com: every entry must be finite"
    if not np.all(np.isfinite(J)):
        return "payload.inertia_per_kg: every entry must be finite"
    if np.abs(J - J.T).max() > 1e-12 * max(np.abs(J).max(), 1e-300):
        return "payload.inertia_per_kg: must be symmetric"
    lam = np.linalg.eigvalsh(J)
    tol = TRIANGLE_TOL * max(abs(lam[2]), 1e-300)
    if lam[0] < -tol:
        return f"payload.inertia_per_kg: must be positive semidefinite, has principal moment {lam[0]:.6g} m^2"
    if lam[0] + lam[1] < lam[2] - tol:
        return (f"payload.inertia_per_kg: principal moments {lam[0]:.6g}, {lam[1]:.6g}, {lam[2]:.6g} m^2 violate the triangle "
                "inequality (no body has them)")
    return None


def _link(el, name: str) -> None:
    what = f"link {name!r} <inertial>"
    inert = el.find("inertial")
    if inert is None:
        return
    _origin(inert, what)
    mass = _number(inert.find("mass"), "value", what + " <mass>", MAX_MASS, "kg")
    i = inert.find("inertia")
    g = {k: (_number(i, k, what + " <inertia>", MAX_INERTIA, "kg m^2") or 0.0) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    J = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]])
    mass = 0.0 if mass is None else mass
    if mass == 0.0 and not np.any(J):
        return  # a massless frame (a tool centre point): as if it had no <inertial>
    problem = body_problem(mass, J)
    if problem is not None:
        raise ScenarioError(f"urdf: {what}: {problem}")


def _joint(el, name: str) -> None:
    what = f"joint {name!r}"
    kind = el.get("type")
    _origin(el, what)
    axis = _numbers(el.find("axis"), "xyz", what + " <axis>", 3)
    mimic = el.find("mimic")
    _number(mimic, "multiplier", what + " <mimic>")
    _number(mimic, "offset", what + " <mimic>")
    if kind not in MOVING:
        return
    if axis is not None and not any(axis):
        raise ScenarioError(f"urdf: {what} <axis> xyz={' '.join(f'{x:g}' for x in axis)!r}: must be nonzero")
    lim, dyn = el.find("limit"), el.find("dynamics")
    for key in ("effort", "velocity"):
        v = _number(lim, key, what + " <limit>")
        if v is not None and not v > 0:
            raise ScenarioError(f"urdf: {what} <limit> {key}={v:g}: must be > 0")
    if kind != "continuous":
        lo, hi = _number(lim, "lower", what + " <limit>"), _number(lim, "upper", what + " <limit>")
        if lo is not None and hi is not None and lo > hi:
            raise ScenarioError(f"urdf: {what} <limit> lower={lo:g} > upper={hi:g}: lower must be <= upper")
    for key in ("damping", "friction"):
        v = _number(dyn, key, what + " <dynamics>")
        if v is not None and v < 0:
            raise ScenarioError(f"urdf: {what} <dynamics> {key}={v:g}: must be >= 0")


# --------------------------------------------------------------------------------------------
# structure
# --------------------------------------------------------------------------------------------

def _names(elements, kind: str) -> list[str]:
    names: list[str] = []
    seen: set[str] = set()
    for el in elements:
        name = el.get("name")
        if not name:
            raise ScenarioError(f"urdf: a <{kind}> has no name (every {kind} needs a unique name)")
        if name in seen:
            raise ScenarioError(f"urdf: {kind} {_clip(name, 80)!r} is defined twice (names must be unique; the second would "
                                "silently replace the first)")
        seen.add(name)
        names.append(name)
    return names


def check_structure(links: list[str], joints: list[tuple[str, str | None, str | None]], robot: str) -> str:
    """The root link of a tree of ``links`` joined by ``joints`` ([(name, parent, child)]); refuses anything else.

    No recursion: a joint closing a kinematic loop makes a link the child of two joints (or leaves links no path
    from the root reaches), and both are found by counting and one walk with an explicit stack."""
    defined = set(links)
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for name, parent, child in joints:
        for end, role in ((parent, "parent"), (child, "child")):
            if end is None:
                raise ScenarioError(f"urdf: joint {name!r} needs <{role} link=...>")
            if end not in defined:
                raise ScenarioError(f"urdf: joint {name!r} names {role} link {_clip(end, 80)!r}, which the URDF does not define")
        assert parent is not None and child is not None  # refused just above
        if parent == child:
            raise ScenarioError(f"urdf: joint {name!r} joins link {parent!r} to itself (a kinematic loop)")
        if child in parent_of:
            raise ScenarioError(f"urdf: link {child!r} is the child of joints {parent_of[child]!r} and {name!r}; a URDF is a "
                                "tree (each link has one parent joint): a kinematic loop or a second parent is not a serial chain")
        parent_of[child] = name
        children.setdefault(parent, []).append(child)
    roots = [x for x in links if x not in parent_of]
    if len(roots) != 1:
        if not roots:
            raise ScenarioError(f"urdf: {robot!r} has no root link (every link is a child: the joints form a loop)")
        raise ScenarioError(f"urdf: {robot!r} must have one root link, has {len(roots)}: {shown(roots)} "
                            "(the others are joined to nothing)")
    reached = {roots[0]}
    stack = [roots[0]]
    while stack:
        for child in children.get(stack.pop(), []):
            if child not in reached:
                reached.add(child)
                stack.append(child)
    lost = [x for x in links if x not in reached]
    if lost:
        raise ScenarioError(f"urdf: {robot!r}: links {shown(lost)} are not reached from the root {roots[0]!r}: their joints "
                            "form a kinematic loop (refused: a serial chain has none)")
    return roots[0]


def checked_root(path, data: bytes | None = None) -> ET.Element:
    """The URDF's root element, parsed safely and checked (module docstring); a one-line ScenarioError otherwise.

    ``data``: the file's bytes when they are already read (``path`` then only names it in messages)."""
    root = parse(path, data)
    robot = root.get("name", Path(str(path)).stem)
    link_els, joint_els = root.findall("link"), root.findall("joint")
    if len(link_els) + len(joint_els) > MAX_ELEMENTS:
        raise ScenarioError(f"urdf: {path}: {len(link_els)} links and {len(joint_els)} joints; at most {MAX_ELEMENTS} in all")
    links = _names(link_els, "link")
    jnames = _names(joint_els, "joint")
    for el, name in zip(link_els, links, strict=True):
        _link(el, name)
    ends = []
    for el, name in zip(joint_els, jnames, strict=True):
        kind = el.get("type")
        if kind not in MOVING + ("fixed",):
            raise ScenarioError(f"urdf: joint {name!r} has type {_clip(str(kind), 40)!r}; allowed: revolute, continuous, "
                                "prismatic, fixed")
        _joint(el, name)
        parent, child = el.find("parent"), el.find("child")
        ends.append((name, None if parent is None else parent.get("link"), None if child is None else child.get("link")))
    check_structure(links, ends, robot)
    return root

