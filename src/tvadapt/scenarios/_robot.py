"""A scenario's models: the plant's (``[plant] model``, or ``[plant] urdf``) and the design's (``[control] design_model``
or ``design_urdf``, default the plant's).

A URDF is read by :func:`tvadapt.models._urdf_chain.chain_model` with the ``[plant]`` keys beside it (``locked``,
``payload``, ``gravity``), once per process and configuration (the file's path, size and time stamp, and the keys):
the model is built from the scenario alone, in any process (a sweep's workers), never looked up in a registry that
only the process that read the file filled. Its name, ``urdf:<robot>@<hash>``, tells configurations apart (the
same robot with and without a payload are two models).

Relative paths: a scenario file's ``urdf`` and ``design_urdf`` are relative to the file
(:func:`resolve_paths`, when it is read); given on the command line (``--set``) or in Python, to the current folder.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from .._errors import ScenarioError
from ..models import MechanicalModel, get_model

_CACHE: dict[tuple, MechanicalModel] = {}
URDF_KEYS = ("locked", "payload", "gravity")  # the [plant] keys that belong to plant.urdf


def resolve_paths(data: dict, base: Path) -> None:
    """``plant.urdf`` and ``control.design_urdf`` of a scenario file's ``data`` made absolute against the file's folder
    ``base`` (in place; an absolute path, a non-string or an empty one is left as it is: the schema refuses it)."""
    for table, key in (("plant", "urdf"), ("control", "design_urdf")):
        t = data.get(table)
        if isinstance(t, dict) and isinstance(t.get(key), str) and t[key] and not os.path.isabs(t[key]):
            t[key] = str((base / t[key]).resolve())


def relative_paths(data: dict, base: Path) -> None:
    """The inverse of :func:`resolve_paths` for a file written into the folder ``base`` (``tvadapt design --out``):
    each absolute URDF path relative to it, so that the scenario and its robot move together."""
    for table, key in (("plant", "urdf"), ("control", "design_urdf")):
        t = data.get(table)
        if isinstance(t, dict) and isinstance(t.get(key), str) and os.path.isabs(t[key]):
            try:
                t[key] = os.path.relpath(t[key], base.resolve())
            except ValueError:  # pragma: no cover - another drive (Windows): kept absolute
                pass


def urdf_model(urdf: str, spec, where: str = "plant.urdf") -> MechanicalModel:
    """The chain model of the URDF file ``urdf`` with ``spec``'s ``locked``, ``payload`` and ``gravity`` (a
    :class:`~tvadapt.scenarios._schema.Plant`); one-line errors name ``where``."""
    from ..models._urdf_chain import GRAVITY, Payload, chain_model
    path = Path(urdf)
    try:
        st = path.stat()
    except OSError as exc:
        raise ScenarioError(f"{where}: cannot read {urdf!r}: {exc.strerror} (a path relative to the scenario file)") from None
    if not path.is_file():
        raise ScenarioError(f"{where}: {urdf!r} is not a file")
    pl = spec.payload
    payload = None
    if pl.link:
        com = tuple(pl.com) or (0.0, 0.0, 0.0)
        if len(com) != 3:
            raise ScenarioError(f"plant.payload.com: needs 3 entries (x, y, z in the link's frame, m), got {len(com)}")
        inertia = tuple(pl.inertia_per_kg) or (0.0, 0.0, 0.0)
        if len(inertia) not in (3, 9):
            raise ScenarioError(f"plant.payload.inertia_per_kg: needs 3 entries (the diagonal) or 9 (a 3x3 matrix), "
                                f"got {len(inertia)}")
        payload = Payload(pl.link, com, inertia if len(inertia) == 3 else (inertia[0:3], inertia[3:6], inertia[6:9]))
    elif pl.com or pl.inertia_per_kg:
        raise ScenarioError("plant.payload.link: needed (the URDF link the payload is fixed to)")
    gravity = tuple(spec.gravity) or GRAVITY
    if len(gravity) != 3:
        raise ScenarioError(f"plant.gravity: needs 3 entries (m/s^2 in the root link's frame), got {len(gravity)}")
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns, tuple(sorted(spec.locked.items())),
           None if payload is None else (payload.link, payload.com, payload.inertia_per_kg), gravity)
    model = _CACHE.get(key)
    if model is None:
        digest = hashlib.sha256(repr(key[3:]).encode() + path.read_bytes()).hexdigest()[:8]
        try:
            model = chain_model(path, locked=dict(spec.locked), payload=payload, gravity=gravity)
        except ScenarioError as exc:
            msg = str(exc)
            if msg.startswith("payload."):  # the payload's link is not one the chain moves
                raise ScenarioError(f"plant.{msg}") from None
            raise ScenarioError(f"{where}: {msg.removeprefix('urdf: ')}") from None
        model.name = f"urdf:{model.chain.robot}@{digest}"
        _CACHE[key] = model
    return model


def plant_model(spec) -> MechanicalModel:
    """The model of ``[plant]`` (a :class:`~tvadapt.scenarios._schema.Plant`): its URDF's, or the registered ``model``."""
    if spec.urdf:
        return urdf_model(spec.urdf, spec)
    try:
        return get_model(spec.model)
    except ValueError as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(f"plant.model: {exc}") from None


def design_model(scenario) -> MechanicalModel:
    """The controllers' model: ``[control] design_urdf`` (with the plant's locked, payload and gravity), else
    ``design_model``, else the plant's."""
    c = scenario.control
    if c.design_urdf:
        return urdf_model(c.design_urdf, scenario.plant_spec, "control.design_urdf")
    if c.design_model:
        return get_model(c.design_model)
    return plant_model(scenario.plant_spec)


def plant_label(spec, quoted: bool = True) -> str:
    """How messages name the plant's model: ``model``'s name (quoted), or ``URDF <path>``."""
    if spec.urdf:
        return f"URDF {spec.urdf}"
    return repr(spec.model) if quoted else str(spec.model)
