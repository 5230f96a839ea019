"""Where tvadapt keeps what it generates: compiled loops and models derived from a Lagrangian.

One root for both, ``$TVADAPT_CACHE_DIR``, else ``$XDG_CACHE_HOME/tvadapt``, else
``~/.cache/tvadapt``; ``engine/`` and ``models/`` below it. Deleting the folder is always safe:
everything in it is rebuilt on the next use.
"""

from __future__ import annotations

import os
from pathlib import Path


def cache_root() -> Path:
    env = os.environ.get("TVADAPT_CACHE_DIR")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "tvadapt"
