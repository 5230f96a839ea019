"""The URDF of a :class:`~tvadapt.models._urdf_chain.ChainModel` as MuJoCo loads it: the same bodies, joints and
inertias, for the MuJoCo plant (``[plant] simulator = "mujoco"``, ``mjcf = "from-urdf"``).

MuJoCo reads URDF itself; what it cannot take from a robot package is changed, and nothing else:

* every ``<visual>`` and ``<collision>`` is removed (their meshes are package files MuJoCo cannot find, and the
  dynamics do not depend on them; the loop has no contacts);
* every joint the model holds ``locked`` becomes ``fixed``, its position folded into its origin (a mimic element
  dropped with it), so that MuJoCo moves the same joints as the model, in the same order;
* the model's payload, when it has one, becomes a link ``payload`` fixed to its URDF link, 1 kg with its centre of
  mass and inertia per kg (the MuJoCo plant scales mass and inertia with ``m_p(t)``:
  ``[plant] mujoco_bodies = { payload = "m_p" }``);
* a ``<mujoco><compiler fusestatic="false"/></mujoco>`` element keeps the fixed links as bodies of their own (the
  payload must stay one to have its mass set; merging bodies would not change the dynamics).

The file is written once into ``<cache>/mujoco/`` (named by its content's hash, atomically). MuJoCo then computes
with its own algorithms (its inertias in principal axes, its recursive Newton-Euler ``mj_rne``, its ``mj_fullM``),
so the plant's dynamics are not tvadapt's: ``tests/test_urdf_mujoco.py`` checks them against the recursion.
"""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

PAYLOAD_LINK = "payload"


def _rpy(R: np.ndarray) -> tuple:
    """URDF's roll-pitch-yaw of a rotation R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = float(np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0])))
    if abs(np.cos(pitch)) < 1e-12:  # gimbal lock: yaw absorbed into roll
        return float(np.arctan2(-R[1, 2], R[1, 1])), pitch, 0.0
    return float(np.arctan2(R[2, 1], R[2, 2])), pitch, float(np.arctan2(R[1, 0], R[0, 0]))


def _origin(el, T: np.ndarray) -> None:
    o = el.find("origin")
    if o is None:
        o = ET.SubElement(el, "origin")
    o.set("xyz", " ".join(repr(float(x)) for x in T[:3, 3]))
    o.set("rpy", " ".join(repr(x) for x in _rpy(T[:3, :3])))


def mujoco_urdf_text(model) -> str:
    """The URDF text MuJoCo loads for ``model`` (a ChainModel read from a URDF file)."""
    from ._urdf_chain import _joint_motion, _transform, _vec
    root = ET.parse(str(model.source)).getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    locked = model.chain.locked
    for j in root.findall("joint"):
        name = j.get("name")
        if name not in locked:
            continue
        kind = j.get("type", "")
        axis = _vec(j.find("axis"), "xyz", (1, 0, 0), f"joint {name!r} <axis>")
        axis = axis / np.sqrt(axis @ axis)
        T = _transform(j.find("origin"), f"joint {name!r}") @ _joint_motion(kind, axis, float(locked[name]))
        _origin(j, T)
        j.set("type", "fixed")
        for tag in ("mimic", "limit", "dynamics", "axis", "safety_controller", "calibration"):
            for el in j.findall(tag):
                j.remove(el)
    if model.payload is not None:
        p = model.payload
        J = np.asarray(p.inertia_per_kg, float)
        J = np.diag(J) if J.shape == (3,) else J
        link = ET.SubElement(root, "link", name=PAYLOAD_LINK)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=" ".join(repr(float(x)) for x in p.com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value="1.0")
        ET.SubElement(inertial, "inertia", ixx=repr(float(J[0, 0])), ixy=repr(float(J[0, 1])), ixz=repr(float(J[0, 2])), iyy=repr(float(J[1, 1])),
                      iyz=repr(float(J[1, 2])), izz=repr(float(J[2, 2])))
        mount = ET.SubElement(root, "joint", name=f"{PAYLOAD_LINK}_mount", type="fixed")
        ET.SubElement(mount, "parent", link=p.link)
        ET.SubElement(mount, "child", link=PAYLOAD_LINK)
        ET.SubElement(mount, "origin", xyz="0 0 0", rpy="0 0 0")
    for el in root.findall("mujoco"):
        root.remove(el)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", fusestatic="false", discardvisual="true")
    return ET.tostring(root, encoding="unicode")


def mujoco_urdf(model) -> Path:
    """The path of :func:`mujoco_urdf_text` for ``model``, written once into the cache."""
    from .._cache import cache_root
    from .._files import write_text_atomic
    text = mujoco_urdf_text(model)
    path = cache_root() / "mujoco" / f"{model.chain.robot}_{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, text)
    return path
