"""``pd-ff``: nominal feed-forward along the desired trajectory plus ``-Kv s`` (PD with Kp = Kv Lambda, Kd = Kv)."""

from __future__ import annotations

from ._family import Family

FAMILIES = (
    Family("pd-ff", "PD plus the nominal feed-forward along the desired trajectory", adaptive=False, feedforward_desired=True),
)
