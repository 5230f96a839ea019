"""Robots described once, derived by the chain builder: the filling arm of the ``filling-arm`` scenario.

Three links in a vertical plane (gravity 9.81 m/s^2 along -z, a positive angle raises the link)
carrying a container at the wrist whose contents, of mass ``m_p(t)``, fill and pour. The numbers
are shared with the URDF and MJCF descriptions of the same robot (docs/models.md).
"""

from __future__ import annotations

from ._chain import Link, Payload, planar_chain

FILLING_ARM_LINKS = (
    Link(length=0.5, mass=4.0, com=0.25, inertia=0.09),
    Link(length=0.4, mass=2.5, com=0.2, inertia=0.035),
    Link(length=0.15, mass=0.6, com=0.08, inertia=0.002),   # wrist and empty container
)
# the container's contents: centre of mass 0.15 m along link 3, inertia 0.001 m_p (a sphere of radius 0.05 m)
FILLING_ARM_PAYLOAD = Payload(name="m_p", link=3, distance=0.15, inertia_per_mass=0.001)
FILLING_ARM_FRICTION = {"viscous": (0.5, 0.3, 0.05), "coulomb": (0.8, 0.5, 0.1)}
FILLING_ARM_TORQUE_LIMIT = (150.0, 80.0, 20.0)


def filling_arm(register: bool = True):
    """The filling arm's model (derived on first use, then loaded from the cache)."""
    return planar_chain("filling-arm", FILLING_ARM_LINKS, payloads=(FILLING_ARM_PAYLOAD,), gravity=(0.0, -9.81),
                        register=register)
