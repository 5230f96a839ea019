"""Robot description files shipped with tvadapt (URDF for Pinocchio, MJCF for MuJoCo).

* ``filling-arm.urdf`` / ``filling-arm.xml``: the three-link vertical arm whose container (body
  ``payload``) fills and pours (docs/mujoco.md);
* ``two-link.urdf`` / ``two-link.xml``: the paper's two-link direct-drive arm (Section 6), with
  link numbers that reproduce p1 = 3.4, p2 = 0.4, p3 = 0.3 of (30).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .._errors import ScenarioError

#: The file suffix of each kind of asset: ``"urdf"`` (a URDF robot) and ``"mjcf"`` (MuJoCo's model of the same robot).
SUFFIXES = {"urdf": ".urdf", "mjcf": ".xml"}


def names() -> list[str]:
    """The shipped files, e.g. ``['filling-arm.urdf', 'filling-arm.xml', ...]``."""
    return sorted(p.name for p in resources.files(__package__).iterdir() if p.name.endswith((".urdf", ".xml")))


def asset_path(name_or_path, kind: str, where: str = "asset") -> Path:
    """A shipped asset by name (``"two-link"`` or ``"two-link.xml"``), or a file path.

    ``kind`` is ``"urdf"`` or ``"mjcf"``; a bare name gets that kind's suffix. A name that is
    neither shipped nor an existing file is a ScenarioError naming ``where``.
    """
    s = str(name_or_path)
    suffix = SUFFIXES[kind]
    shipped = resources.files(__package__)
    for cand in (s, s + suffix):
        if cand in names():
            with resources.as_file(shipped.joinpath(cand)) as p:
                return Path(p)
    p = Path(s).expanduser()
    if p.is_file():
        return p
    own = [n[: -len(suffix)] for n in names() if n.endswith(suffix)]
    raise ScenarioError(f"{where}: no file or shipped {kind.upper()} asset {s!r}; shipped: {', '.join(own)}")

__all__ = ["names", "asset_path", "SUFFIXES"]
