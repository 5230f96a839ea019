"""A planar serial chain of revolute joints, described by its links, as a Lagrangian.

Link i (1-based) has length ``l_i``, mass ``m_i``, centre of mass ``c_i`` along the link from
joint i, and inertia ``I_i`` about its centre of mass (about the joint axis). Its absolute angle
is ``theta_i = q_1 + ... + q_i``; joint i sits at ``O_i = sum_{a<i} l_a e(theta_a)`` with
``e(theta) = (cos theta, sin theta)`` in the plane of motion. With the barycentric parameters
``J_i = I_i + m_i c_i**2`` (inertia about joint i) and ``mc_i = m_i c_i`` (first moment),

    T_i = 1/2 m_i |dO_i|^2 + mc_i w_i (dO_i . e_perp(theta_i)) + 1/2 J_i w_i^2,     w_i = dq_1 + ... + dq_i
    V_i = -(m_i gvec . O_i + mc_i gvec . e(theta_i))

are linear in (J_i, mc_i, m_i), the chain's parameters (the centre of mass is on the link's axis).
A payload is a body fixed to link j at distance r along it, of mass ``m`` (a named, possibly
time-varying parameter) and inertia ``k * m`` about its centre of mass: it adds ``m`` times the
same terms with ``J = r**2 + k`` and ``mc = r``, so the model stays linear in its mass.

The numbers given for the links are the plant's true values: they become the constant part
``phi0`` of the model's physical map, and the payload masses its physical quantities.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass

from ._error import SymbolicError


@dataclass(frozen=True)
class Link:
    length: float
    mass: float
    com: float
    inertia: float
    joint: str = "revolute"


@dataclass(frozen=True)
class Payload:
    name: str          # the parameter (and physical quantity) name of its mass, e.g. "m_p"
    link: int          # 1-based link it is fixed to
    distance: float    # its centre of mass along that link from the link's joint (m)
    inertia_per_mass: float = 0.0  # its inertia about its centre of mass is inertia_per_mass * mass (m^2)


def _check(links, payloads, gravity):
    if not links:
        raise SymbolicError("planar_chain: links: give at least one link")
    for i, lk in enumerate(links, 1):
        if lk.joint != "revolute":
            raise SymbolicError(f"planar_chain: links[{i}].joint: only 'revolute' is supported, got {lk.joint!r}")
        for f in ("length", "mass", "com", "inertia"):
            v = getattr(lk, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v)) or v < 0:
                raise SymbolicError(f"planar_chain: links[{i}].{f}: must be a finite number >= 0, got {v!r}")
    names = set()
    for p in payloads:
        if not (1 <= p.link <= len(links)):
            raise SymbolicError(f"planar_chain: payload {p.name}: link must be in 1..{len(links)}, got {p.link}")
        if not p.name.isidentifier() or p.name in names:
            raise SymbolicError(f"planar_chain: payload name {p.name!r} must be a distinct identifier")
        names.add(p.name)
    if len(gravity) != 2 or not all(math.isfinite(g) for g in gravity):
        raise SymbolicError("planar_chain: gravity must be a vector (gx, gz) in the plane of motion")


def planar_chain(name: str, links, payloads=(), gravity=(0.0, -9.81), known_links: bool = False,
                 base: bool = True, register: bool = True):
    """The model of a planar revolute chain (see the module docstring); cached and registered under ``name``.

    ``gravity``: the gravity vector in the plane (x, z), e.g. (0, -9.81) for a vertical plane
    with z up, (0, 0) for a horizontal one. ``known_links``: substitute the links' numbers
    instead of estimating (J_i, mc_i, m_i); then only payload masses (and ``known``) remain.
    Payload masses vary in time. ``base``: reduce to base parameters (``model.base_parameters``).
    """
    from ._lagrangian import cached_model, lagrangian_model
    links, payloads = tuple(links), tuple(payloads)
    _check(links, payloads, gravity)
    key_text = json.dumps({"planar_chain": name, "links": [asdict(lk) for lk in links],
                           "payloads": [asdict(p) for p in payloads], "gravity": [float(g) for g in gravity],
                           "known_links": bool(known_links), "base": bool(base)}, sort_keys=True)
    model = cached_model(name, key_text)
    if model is not None:  # the cached module: no SymPy, no derivation
        if register:
            from .._registry import register_model
            register_model(name, model)
        return model
    from ._lagrangian import _sympy
    sp = _sympy()
    n = len(links)
    q = list(sp.symbols(f"q1:{n + 1}", real=True))
    dq = list(sp.symbols(f"dq1:{n + 1}", real=True))
    gx, gz = (sp.Float(float(g)) for g in gravity)
    theta = [sum(q[: i + 1]) for i in range(n)]
    w = [sum(dq[: i + 1]) for i in range(n)]
    L = [sp.Float(float(lk.length)) for lk in links]

    def body_terms(i):
        """(coefficient of m, of mc, of J) in T and in V for a body on link i (0-based)."""
        v2 = sum(L[a] * L[b] * w[a] * w[b] * sp.cos(theta[a] - theta[b]) for a in range(i) for b in range(i))
        vperp = sum(L[a] * w[a] * sp.cos(theta[i] - theta[a]) for a in range(i))
        gO = sum(L[a] * (gx * sp.cos(theta[a]) + gz * sp.sin(theta[a])) for a in range(i))
        ge = gx * sp.cos(theta[i]) + gz * sp.sin(theta[i])
        return (v2 / 2, w[i] * vperp, w[i] ** 2 / 2), (-gO, -ge, sp.Integer(0))

    T, V = sp.Integer(0), sp.Integer(0)
    params, physical, known = [], {}, {}
    for i, lk in enumerate(links):
        J, mc, m = sp.symbols(f"J{i + 1} mc{i + 1} m{i + 1}")
        (tm, tmc, tJ), (vm, vmc, _) = body_terms(i)
        T += m * tm + mc * tmc + J * tJ
        V += m * vm + mc * vmc
        values = {J: lk.inertia + lk.mass * lk.com**2, mc: lk.mass * lk.com, m: lk.mass}
        if known_links:
            known.update(values)
        else:
            params += [J, mc, m]
            physical.update(values)
    tv = []
    for p in payloads:
        mp = sp.Symbol(p.name)
        (tm, tmc, tJ), (vm, vmc, _) = body_terms(p.link - 1)
        r, k = sp.Float(float(p.distance)), sp.Float(float(p.inertia_per_mass))
        T += mp * (tm + r * tmc + (r**2 + k) * tJ)
        V += mp * (vm + r * vmc)
        params.append(mp)
        physical[mp] = mp
        tv.append(mp)
    if not params:
        raise SymbolicError("planar_chain: nothing is unknown (known_links with no payload): there is nothing to adapt")
    return lagrangian_model(name, q=q, dq=dq, T=T, V=V, parameters=params, time_varying=tv, known=known,
                            physical=physical, base=base, register=register, key_text=key_text)
