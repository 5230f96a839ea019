"""``pd-ff``: nominal feed-forward along the desired trajectory plus ``-Kv s`` (PD with Kp = Kv Lambda, Kd = Kv)."""

from __future__ import annotations

from ._family import Family

PD_FF = Family("pd-ff", "PD plus the nominal feed-forward along the desired trajectory", adaptive=False,
               feedforward_desired=True, colour="#ff7f0e")  # orange
FAMILIES = (PD_FF,)
