"""The recursive Newton-Euler form of a serial chain's dynamics and of its Slotine-Li regressor, over the robot as data.

Every function here takes the robot as one float64 array ``ctx`` (its layout: :func:`context_layout`; built by
:mod:`tvadapt.models._urdf_chain`) and writes into ``out``. They are plain functions of floats and arrays, so the very
same code runs by Python and compiled by numba once per installation, for every robot
(:mod:`tvadapt.engine._models` compiles them as C functions taking ``ctx`` as their first argument). ``ctx`` also
holds the functions' scratch space and caches, so nothing is allocated per call (a model is therefore not for two
threads at once).

**Spatial algebra.** Body i's frame is its joint's frame after the joint's motion (URDF: the child link's frame).
A motion vector is ``u = [w; v]`` (angular; linear velocity of the point at the frame's origin), a force
``F = [n; f]``. With ``E`` the rotation from the parent's coordinates to body i's and ``r`` the body's origin in the
parent's coordinates, a parent motion vector is ``X u = [E w; E (v + w x r)]`` in body coordinates. The cross products
are ``u1 x u2 = [w1 x w2; w1 x v2 + v1 x w2]`` and ``u x* F = [w x n + v x f; w x f]``. A body's inertia about its frame's
origin is linear in its ten parameters ``pi = [m, hx, hy, hz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` (mass, first moment
``h = m c``, rotational inertia about the origin; Pinocchio's order): ``I u = [Ib w + h x v; m v - h x w]``.
The joint's motion subspace is ``S = [a; 0]`` (revolute about the unit axis a) or ``[0; a]`` (prismatic). A revolute
joint's ``E = (R Rot(a, q))^T = R^T - sin q [a]x R^T + (1 - cos q) [a]x^2 R^T`` (Rodrigues), with the three constant
matrices stored per joint.

**Newton-Euler.** With ``V_i`` body i's velocity, ``A_i`` its acceleration (the base's is ``-g``, which adds gravity)
and ``psi_{j,i}`` joint j's motion subspace carried into body i (``psi_{j,j} = S_j``, ``psi_{j,i} = X_i psi_{j,i-1}``),

    V_i = X_i V_{i-1} + S_i dq_i,     A_i = X_i A_{i-1} + S_i ddq_i + V_i x S_i dq_i,
    f_i = I_i A_i + V_i x* I_i V_i,   tau_j = sum_{i >= j} psi_{j,i} . f_i                  (RNEA)

gives ``tau = M ddq + h(q, dq) + g`` with ``h(dq) = C(q, dq) dq``. Its velocity terms are a quadratic form in dq.

**The Slotine-Li form, derived.** Law (10) needs ``M ddqr + C(q, dq) dqr + g`` for two different velocities and the
Christoffel C, ``(C(q, v) w)_k = sum_ij Gamma_kij v_i w_j`` with ``Gamma_kij = 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k)``.
Since ``Gamma_kij = Gamma_kji``, ``B(v, w) = C(q, v) w`` is a *symmetric* bilinear form with ``B(v, v) = h(v)``, and a
symmetric bilinear form is fixed by its quadratic form (polarisation: ``B(v, w) = 1/2 [h(v + w) - h(v) - h(w)]``). So
replace each product of two velocities in the RNEA above by its symmetrised product of the velocity ``V`` propagated
from ``v = dq`` and the velocity ``W`` propagated from ``w = dqr``:

    V_i = X_i V_{i-1} + S_i dq_i,     W_i = X_i W_{i-1} + S_i dqr_i,
    A_i = X_i A_{i-1} + S_i ddqr_i + 1/2 (V_i x S_i dqr_i + W_i x S_i dq_i),
    f_i = I_i A_i + 1/2 (V_i x* I_i W_i + W_i x* I_i V_i),     tau_j = sum_{i >= j} psi_{j,i} . f_i     (SL)

The result is bilinear and symmetric in (dq, dqr), equals RNEA's h(dq) at dqr = dq, and is linear in ddqr and
gravity as RNEA is; by the uniqueness just stated it is exactly ``M ddqr + C(q, dq) dqr + g`` with the Christoffel C,
in one forward pass with two velocity propagations (the symmetric counterpart of Niemeyer and Slotine's recursion,
whose unsymmetrised ``V x* I W`` gives a skew-symmetric but not the Christoffel C).

**The regressor.** Every term of (SL) is linear in each body's ``pi_i``: ``f_i = Phi_i pi_i`` with the 6 x 10 matrix
``Phi_i`` of body i's (A, V, W), and joint j's row on body i's parameters is ``Y1[j, i] = psi_{j,i}' Phi_i`` (i >= j).
From ``I u`` and ``u x* F`` above, ``Phi``'s columns are (``[a]`` the cross-product matrix of a 3-vector):

    m:   [0; a_v + 1/2 (w_V x v_W + w_W x v_V)]
    h:   [-[a_v] + 1/2 (w_W v_V' - v_W w_V' - v_V w_W' + w_V v_W');  [a_w] + 1/2 (w_W w_V' + w_V w_W') - (w_V . w_W) 1]
    Ib:  [L(a_w) + 1/2 ([w_V] L(w_W) + [w_W] L(w_V));  0]          (Ib u = L(u) [Ixx, Ixy, Iyy, Ixz, Iyz, Izz])

(the velocity products' terms in h's upper block that are multiples of h cancel, and so do m's upper ones). Each
body's Phi is built once, and each of the n (n + 1) / 2 rows is 39 products. ``Y2[j, i] = beta(psi_{j,i}, A_i)`` with A
from ``x`` alone (no velocity, no gravity) and ``u1' I u2 = beta(u1, u2) . pi`` (m ``v1.v2``; h ``v2 x w1 + v1 x w2``;
Ib the symmetric products of w1, w2): ``Y2 dphi = M(q, dphi) x``.

**M, C and g.** ``M[j, k] = sum_{i >= k} psi_{j,i}' (I_i psi_{k,i})`` (j <= k), with the products ``I_i psi_{k,i}`` kept.
``C(q, dq)``'s column k is (SL) with ``dqr = e_k``, no acceleration and no gravity: then ``W_i = psi_{k,i}`` (i >= k) and,
unrolling A's recursion (``X (a x b) = X a x X b``), ``A_i = psi_{k,i} x (R_{k,i} - V_i / 2)`` with
``R_{k,i} = sum_{k < l <= i} psi_{l,i} dq_l`` (the velocity of body i relative to body k), so that body i's force for
column k is ``I_i A_i + 1/2 (V_i x* I_i psi_{k,i} + psi_{k,i} x* I_i V_i)``: for each body, the columns k = i, i-1, .., 0
in turn, with ``R`` one term longer each time. ``g`` is (SL) with no velocity and no acceleration.

**The model's parameters.** The full vector ``Pi`` (10 n) maps to the model's ``phi`` (m) through a sparse matrix
``G`` stored as triples ``(full index, model index, coefficient)``: ``Y_model = Y_full G`` and the full parameters seen
by M, C, g are ``Pi = G phi`` (the base parameters select columns; a payload column is a combination of the last
body's ten). All of it is linear in Pi, so ``Pi = G phi`` needs no physical consistency (a regrouped mass may be
negative). Since M is linear in phi, ``M(q, 0) = 0`` for a finite q without a pass (the plant's
``M(q, dphi/dt)`` while the parameters hold still).

**Caches.** The kernel evaluates several functions at the same point: the plant's M, C, g and ``M(q, dphi)`` at
each RK4 stage, the law's Y1 and Y2 at the measured q. ``ctx`` keeps the q of its kinematics (E, r, psi), the phi of
its ``Pi`` and whether the products ``I_i psi_{k,i}`` are those of both, and a function recomputes only what its
arguments changed (compared bit for bit, the sign of a zero included, so a result never depends on what was
evaluated before).

Every operation is a scalar one in a fixed order (no ``@``, no fastmath), so numba and Python give the same bits.
"""

from __future__ import annotations

import math

import numpy as np

# ctx header: [length, n, m, nnz, then the offsets of the sections of SECTIONS, in order]
H_LEN, H_N, H_M, H_NNZ = 0, 1, 2, 3
SECTIONS = ("joint", "grav", "trip", "gcol", "gstart", "gsel", "E", "r", "psi", "pi", "flags", "qkey", "phikey", "Ipsi", "Vb",
            "IV", "Yf", "V", "W", "A", "U", "F", "T", "Phi")
(H_JOINT, H_GRAV, H_TRIP, H_GCOL, H_GSTART, H_GSEL, H_E, H_R, H_PSI, H_PI, H_FLAGS, H_QKEY, H_PHIKEY, H_IPSI, H_VB,
 H_IV, H_YF, H_V, H_W, H_A, H_U, H_F, H_T, H_PHI) = range(4, 4 + len(SECTIONS))
HEADER = 4 + len(SECTIONS)
# a joint's record: type (0 revolute, 1 prismatic), axis (3), R (3x3 row-major: the joint frame in the parent's), p (3),
# then E's three matrices (row-major): R^T, -[a]x R^T, [a]x^2 R^T
JOINT_RECORD = 43
J_TYPE, J_AXIS, J_R, J_P, J_E0, J_E1, J_E2 = 0, 1, 4, 13, 16, 25, 34
REVOLUTE, PRISMATIC = 0.0, 1.0
# flags: kinematics valid for qkey, Pi valid for phikey, Ipsi valid for both
F_KIN, F_PAR, F_IPSI = 0, 1, 2


def context_layout(n: int, m: int, nnz: int) -> dict:
    """The offsets of ctx's sections for n joints, m model parameters and nnz triples of G; ``"length"`` the total."""
    sizes = {"joint": JOINT_RECORD * n, "grav": 3, "trip": 3 * nnz, "gcol": 2 * nnz, "gstart": m + 1, "gsel": m, "E": 9 * n,
             "r": 3 * n, "psi": 6 * n * n, "pi": 10 * n, "flags": 4, "qkey": n, "phikey": m, "Ipsi": 6 * n * n,
             "Vb": 6 * n, "IV": 6 * n, "Yf": 10 * n * n, "V": 6, "W": 6, "A": 6, "U": 6, "F": 6, "T": 12, "Phi": 39}
    off, at = {}, HEADER
    for name in SECTIONS:
        off[name] = at
        at += sizes[name]
    off["length"] = at
    return off


def make_context(joint_type, axis, R, p, gravity, triples, m: int) -> np.ndarray:
    """ctx for joints (type, unit axis, placement R, p in the parent body's frame), gravity (base frame) and G."""
    n = len(joint_type)
    trip = sorted((int(f), int(d), float(c)) for f, d, c in triples)
    off = context_layout(n, m, len(trip))
    ctx = np.zeros(off["length"])
    ctx[H_LEN], ctx[H_N], ctx[H_M], ctx[H_NNZ] = off["length"], n, m, len(trip)
    for h, name in enumerate(SECTIONS, start=H_JOINT):
        ctx[h] = off[name]
    for i in range(n):
        b = off["joint"] + JOINT_RECORD * i
        a = np.asarray(axis[i], float)
        Ri = np.asarray(R[i], float).reshape(3, 3)
        K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        ctx[b + J_TYPE] = joint_type[i]
        ctx[b + J_AXIS: b + J_AXIS + 3] = a
        ctx[b + J_R: b + J_R + 9] = Ri.reshape(9)
        ctx[b + J_P: b + J_P + 3] = p[i]
        ctx[b + J_E0: b + J_E0 + 9] = Ri.T.reshape(9)
        ctx[b + J_E1: b + J_E1 + 9] = (-K @ Ri.T).reshape(9)
        ctx[b + J_E2: b + J_E2 + 9] = (K @ K @ Ri.T).reshape(9)
    ctx[off["grav"]: off["grav"] + 3] = gravity
    for t, (f, d, c) in enumerate(trip):
        ctx[off["trip"] + 3 * t: off["trip"] + 3 * t + 3] = (f, d, c)
    by_col = sorted(trip, key=lambda t: (t[1], t[0]))  # G by model column: (full index, coefficient), column d's from
    for t, (f, _, c) in enumerate(by_col):           # gstart[d] to gstart[d + 1]
        ctx[off["gcol"] + 2 * t: off["gcol"] + 2 * t + 2] = (f, c)
    for d in range(m + 1):
        ctx[off["gstart"] + d] = sum(1 for _, dd, _ in trip if dd < d)
    for d in range(m):  # the full index that column d copies, or -1 (a combination, or no triple)
        col = [(f, c) for f, dd, c in trip if dd == d]
        ctx[off["gsel"] + d] = col[0][0] if len(col) == 1 and col[0][1] == 1.0 else -1.0
    return ctx  # every flag 0: nothing cached yet; Yf's blocks below the diagonal 0 for good


# --------------------------------------------------------------------------------------------
# the caches: kinematics at q, Pi = G phi, the products I_i psi_{k,i}
# --------------------------------------------------------------------------------------------

def _same(a, b):
    """a and b are the same float (a NaN is never the same; 0.0 and -0.0 differ)."""
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def ensure_kinematics(ctx, q):
    """ctx's kinematics (:func:`kinematics`) at q, unless they are already."""
    n = int(ctx[H_N])
    ofl, ok = int(ctx[H_FLAGS]), int(ctx[H_QKEY])
    if ctx[ofl + F_KIN] == 1.0:
        same = True
        for i in range(n):
            if not _same(q[i], ctx[ok + i]):
                same = False
                break
        if same:
            return
    kinematics(ctx, q)
    for i in range(n):
        ctx[ok + i] = q[i]
    ctx[ofl + F_KIN] = 1.0
    ctx[ofl + F_IPSI] = 0.0


def set_parameters(ctx, phi):
    """ctx's full parameters Pi = G phi, unless they are already."""
    m = int(ctx[H_M])
    ofl, ok = int(ctx[H_FLAGS]), int(ctx[H_PHIKEY])
    if ctx[ofl + F_PAR] == 1.0:
        same = True
        for d in range(m):
            if not _same(phi[d], ctx[ok + d]):
                same = False
                break
        if same:
            return
    scatter_parameters(ctx, phi)
    for d in range(m):
        ctx[ok + d] = phi[d]
    ctx[ofl + F_PAR] = 1.0
    ctx[ofl + F_IPSI] = 0.0


def scatter_parameters(ctx, phi):
    """ctx's full parameters Pi = G phi (always; :func:`set_parameters` is the cached form)."""
    n, nnz = int(ctx[H_N]), int(ctx[H_NNZ])
    opi, otr = int(ctx[H_PI]), int(ctx[H_TRIP])
    for k in range(10 * n):
        ctx[opi + k] = 0.0
    for t in range(nnz):
        f = int(ctx[otr + 3 * t])
        d = int(ctx[otr + 3 * t + 1])
        ctx[opi + f] = ctx[opi + f] + ctx[otr + 3 * t + 2] * phi[d]
    ctx[int(ctx[H_FLAGS]) + F_PAR] = 0.0  # the key is set_parameters'
    ctx[int(ctx[H_FLAGS]) + F_IPSI] = 0.0


def ensure_inertia_psi(ctx):
    """``Ipsi_{k,i} = I_i psi_{k,i}`` (k <= i) for ctx's kinematics and Pi, unless they are already."""
    ofl = int(ctx[H_FLAGS])
    if ctx[ofl + F_IPSI] == 1.0:
        return
    n = int(ctx[H_N])
    op, oI = int(ctx[H_PSI]), int(ctx[H_IPSI])
    for i in range(n):
        for k in range(i + 1):
            inertia_times(ctx, i, op + 6 * (n * i + k), oI + 6 * (n * i + k))
    ctx[ofl + F_IPSI] = 1.0


def kinematics(ctx, q):
    """Each body's (E, r) at ``q`` and every ``psi_{j,i}`` (j <= i), into ctx's scratch (always; see
    :func:`ensure_kinematics`)."""
    n = int(ctx[H_N])
    oj, oE, orr, op = int(ctx[H_JOINT]), int(ctx[H_E]), int(ctx[H_R]), int(ctx[H_PSI])
    for i in range(n):
        b = oj + JOINT_RECORD * i
        ax, ay, az = ctx[b + J_AXIS], ctx[b + J_AXIS + 1], ctx[b + J_AXIS + 2]
        e = oE + 9 * i
        rr = orr + 3 * i
        if ctx[b + J_TYPE] == REVOLUTE:
            s = np.sin(q[i])
            t = 1.0 - np.cos(q[i])
            for k in range(9):
                ctx[e + k] = ctx[b + J_E0 + k] + s * ctx[b + J_E1 + k] + t * ctx[b + J_E2 + k]
            for k in range(3):
                ctx[rr + k] = ctx[b + J_P + k]
        else:
            for k in range(9):
                ctx[e + k] = ctx[b + J_E0 + k]
            for k in range(3):  # p + q R a
                ctx[rr + k] = ctx[b + J_P + k] + q[i] * (ctx[b + J_R + 3 * k] * ax + ctx[b + J_R + 3 * k + 1] * ay
                                                         + ctx[b + J_R + 3 * k + 2] * az)
        # psi_{j,i} = X_i psi_{j,i-1} (j < i), psi_{i,i} = S_i
        for j in range(i):
            to_body(ctx, i, op + 6 * (n * (i - 1) + j), op + 6 * (n * i + j))
        d = op + 6 * (n * i + i)
        for k in range(6):
            ctx[d + k] = 0.0
        if ctx[b + J_TYPE] == REVOLUTE:
            ctx[d], ctx[d + 1], ctx[d + 2] = ax, ay, az
        else:
            ctx[d + 3], ctx[d + 4], ctx[d + 5] = ax, ay, az


# --------------------------------------------------------------------------------------------
# spatial operations on 6-vectors in ctx (at offsets)
# --------------------------------------------------------------------------------------------

def to_body(ctx, i, src, dst):
    """ctx[dst:dst+6] = X_i ctx[src:src+6] (a motion vector from the parent's coordinates into body i's; dst may be
    src)."""
    e = int(ctx[H_E]) + 9 * i
    rr = int(ctx[H_R]) + 3 * i
    rx, ry, rz = ctx[rr], ctx[rr + 1], ctx[rr + 2]
    wx, wy, wz = ctx[src], ctx[src + 1], ctx[src + 2]
    vx = ctx[src + 3] + (wy * rz - wz * ry)
    vy = ctx[src + 4] + (wz * rx - wx * rz)
    vz = ctx[src + 5] + (wx * ry - wy * rx)
    for k in range(3):
        ctx[dst + k] = ctx[e + 3 * k] * wx + ctx[e + 3 * k + 1] * wy + ctx[e + 3 * k + 2] * wz
        ctx[dst + 3 + k] = ctx[e + 3 * k] * vx + ctx[e + 3 * k + 1] * vy + ctx[e + 3 * k + 2] * vz


def add_joint(ctx, i, dst, rate):
    """ctx[dst:dst+6] += S_i rate."""
    b = int(ctx[H_JOINT]) + JOINT_RECORD * i
    k0 = dst if ctx[b + J_TYPE] == REVOLUTE else dst + 3
    ctx[k0] = ctx[k0] + ctx[b + J_AXIS] * rate
    ctx[k0 + 1] = ctx[k0 + 1] + ctx[b + J_AXIS + 1] * rate
    ctx[k0 + 2] = ctx[k0 + 2] + ctx[b + J_AXIS + 2] * rate


def cross_joint_half(ctx, i, u, rate, dst):
    """ctx[dst:dst+6] += 1/2 u x (S_i rate), u a motion vector at offset u."""
    b = int(ctx[H_JOINT]) + JOINT_RECORD * i
    sx, sy, sz = 0.5 * rate * ctx[b + J_AXIS], 0.5 * rate * ctx[b + J_AXIS + 1], 0.5 * rate * ctx[b + J_AXIS + 2]
    wx, wy, wz = ctx[u], ctx[u + 1], ctx[u + 2]
    if ctx[b + J_TYPE] == REVOLUTE:  # [w x s; v x s]
        vx, vy, vz = ctx[u + 3], ctx[u + 4], ctx[u + 5]
        ctx[dst] = ctx[dst] + (wy * sz - wz * sy)
        ctx[dst + 1] = ctx[dst + 1] + (wz * sx - wx * sz)
        ctx[dst + 2] = ctx[dst + 2] + (wx * sy - wy * sx)
        ctx[dst + 3] = ctx[dst + 3] + (vy * sz - vz * sy)
        ctx[dst + 4] = ctx[dst + 4] + (vz * sx - vx * sz)
        ctx[dst + 5] = ctx[dst + 5] + (vx * sy - vy * sx)
    else:  # [0; w x s]
        ctx[dst + 3] = ctx[dst + 3] + (wy * sz - wz * sy)
        ctx[dst + 4] = ctx[dst + 4] + (wz * sx - wx * sz)
        ctx[dst + 5] = ctx[dst + 5] + (wx * sy - wy * sx)


def motion_cross(ctx, u, w, dst):
    """ctx[dst:dst+6] = u x w (motion vectors at offsets u, w)."""
    w1x, w1y, w1z, v1x, v1y, v1z = ctx[u], ctx[u + 1], ctx[u + 2], ctx[u + 3], ctx[u + 4], ctx[u + 5]
    w2x, w2y, w2z, v2x, v2y, v2z = ctx[w], ctx[w + 1], ctx[w + 2], ctx[w + 3], ctx[w + 4], ctx[w + 5]
    ctx[dst] = w1y * w2z - w1z * w2y
    ctx[dst + 1] = w1z * w2x - w1x * w2z
    ctx[dst + 2] = w1x * w2y - w1y * w2x
    ctx[dst + 3] = (w1y * v2z - w1z * v2y) + (v1y * w2z - v1z * w2y)
    ctx[dst + 4] = (w1z * v2x - w1x * v2z) + (v1z * w2x - v1x * w2z)
    ctx[dst + 5] = (w1x * v2y - w1y * v2x) + (v1x * w2y - v1y * w2x)


def inertia_times(ctx, i, u, dst):
    """ctx[dst:dst+6] = I_i u (body i's inertia from ctx's full parameters Pi)."""
    p = int(ctx[H_PI]) + 10 * i
    m, hx, hy, hz = ctx[p], ctx[p + 1], ctx[p + 2], ctx[p + 3]
    ixx, ixy, iyy, ixz, iyz, izz = ctx[p + 4], ctx[p + 5], ctx[p + 6], ctx[p + 7], ctx[p + 8], ctx[p + 9]
    wx, wy, wz, vx, vy, vz = ctx[u], ctx[u + 1], ctx[u + 2], ctx[u + 3], ctx[u + 4], ctx[u + 5]
    ctx[dst] = (ixx * wx + ixy * wy + ixz * wz) + (hy * vz - hz * vy)
    ctx[dst + 1] = (ixy * wx + iyy * wy + iyz * wz) + (hz * vx - hx * vz)
    ctx[dst + 2] = (ixz * wx + iyz * wy + izz * wz) + (hx * vy - hy * vx)
    ctx[dst + 3] = m * vx - (hy * wz - hz * wy)
    ctx[dst + 4] = m * vy - (hz * wx - hx * wz)
    ctx[dst + 5] = m * vz - (hx * wy - hy * wx)


def force_cross_half_add(ctx, u, F, dst):
    """ctx[dst:dst+6] += 1/2 u x* F (u a motion vector, F a force, at offsets)."""
    wx, wy, wz, vx, vy, vz = ctx[u], ctx[u + 1], ctx[u + 2], ctx[u + 3], ctx[u + 4], ctx[u + 5]
    nx, ny, nz, fx, fy, fz = ctx[F], ctx[F + 1], ctx[F + 2], ctx[F + 3], ctx[F + 4], ctx[F + 5]
    ctx[dst] = ctx[dst] + 0.5 * ((wy * nz - wz * ny) + (vy * fz - vz * fy))
    ctx[dst + 1] = ctx[dst + 1] + 0.5 * ((wz * nx - wx * nz) + (vz * fx - vx * fz))
    ctx[dst + 2] = ctx[dst + 2] + 0.5 * ((wx * ny - wy * nx) + (vx * fy - vy * fx))
    ctx[dst + 3] = ctx[dst + 3] + 0.5 * (wy * fz - wz * fy)
    ctx[dst + 4] = ctx[dst + 4] + 0.5 * (wz * fx - wx * fz)
    ctx[dst + 5] = ctx[dst + 5] + 0.5 * (wx * fy - wy * fx)


def dot6(ctx, a, b):
    """ctx[a:a+6] . ctx[b:b+6]."""
    return (((ctx[a] * ctx[b] + ctx[a + 1] * ctx[b + 1]) + (ctx[a + 2] * ctx[b + 2] + ctx[a + 3] * ctx[b + 3]))
            + (ctx[a + 4] * ctx[b + 4] + ctx[a + 5] * ctx[b + 5]))


def _propagate(ctx, i, dq, dqr, ddqr, gravity):
    """V, W and A of body i from body i-1's (in place), as in (SL); the base's A is -g when ``gravity``."""
    oV, oW, oA = int(ctx[H_V]), int(ctx[H_W]), int(ctx[H_A])
    if i == 0:
        og = int(ctx[H_GRAV])
        for k in range(6):
            ctx[oV + k] = 0.0
            ctx[oW + k] = 0.0
            ctx[oA + k] = 0.0
        if gravity:
            for k in range(3):
                ctx[oA + 3 + k] = -ctx[og + k]
    to_body(ctx, i, oV, oV)
    to_body(ctx, i, oW, oW)
    to_body(ctx, i, oA, oA)
    add_joint(ctx, i, oV, dq[i])
    add_joint(ctx, i, oW, dqr[i])
    add_joint(ctx, i, oA, ddqr[i])
    cross_joint_half(ctx, i, oV, dqr[i], oA)
    cross_joint_half(ctx, i, oW, dq[i], oA)


def slotine_li_torque(ctx, dq, dqr, ddqr, gravity, out):
    """out = M ddqr + C(q, dq) dqr (+ g when ``gravity``), (SL), at ctx's kinematics and Pi."""
    n = int(ctx[H_N])
    oV, oW, oA, oF, ot, op = int(ctx[H_V]), int(ctx[H_W]), int(ctx[H_A]), int(ctx[H_F]), int(ctx[H_T]), int(ctx[H_PSI])
    for j in range(n):
        out[j] = 0.0
    for i in range(n):
        _propagate(ctx, i, dq, dqr, ddqr, gravity)
        inertia_times(ctx, i, oA, oF)
        inertia_times(ctx, i, oW, ot)
        force_cross_half_add(ctx, oV, ot, oF)
        inertia_times(ctx, i, oV, ot)
        force_cross_half_add(ctx, oW, ot, oF)
        for j in range(i + 1):
            out[j] = out[j] + dot6(ctx, op + 6 * (n * i + j), oF)


# --------------------------------------------------------------------------------------------
# the model contract's five functions, in their _into form (ctx first, out last)
# --------------------------------------------------------------------------------------------

def _all_zero_at_finite(q, phi):
    for d in range(phi.shape[0]):
        if phi[d] != 0.0:
            return False
    for i in range(q.shape[0]):
        if not math.isfinite(q[i]):
            return False
    return True


def mass_matrix_into(ctx, q, phi, out):
    """M(q, phi): ``M[j, k] = sum_{i >= k} psi_{j,i}' Ipsi_{k,i}`` (j <= k); ``M(q, 0) = 0`` at once."""
    n = int(ctx[H_N])
    if _all_zero_at_finite(q, phi):
        for j in range(n):
            for k in range(n):
                out[j, k] = 0.0
        return
    ensure_kinematics(ctx, q)
    set_parameters(ctx, phi)
    ensure_inertia_psi(ctx)
    op, oI = int(ctx[H_PSI]), int(ctx[H_IPSI])
    for k in range(n):
        for j in range(k + 1):
            acc = 0.0
            for i in range(k, n):
                acc += dot6(ctx, op + 6 * (n * i + j), oI + 6 * (n * i + k))
            out[j, k] = acc
            out[k, j] = acc


def coriolis_matrix_into(ctx, q, dq, phi, out):
    """The Christoffel C(q, dq, phi): column k is (SL) with dqr = e_k, no acceleration and no gravity; body i's force
    for it is ``I_i A + 1/2 (V_i x* Ipsi_{k,i} + psi_{k,i} x* I_i V_i)`` with ``A = psi_{k,i} x (R_{k,i} - V_i / 2)``."""
    n = int(ctx[H_N])
    ensure_kinematics(ctx, q)
    set_parameters(ctx, phi)
    ensure_inertia_psi(ctx)
    op, oI, oVb, oIV = int(ctx[H_PSI]), int(ctx[H_IPSI]), int(ctx[H_VB]), int(ctx[H_IV])
    oR, oU, oA, oF = int(ctx[H_W]), int(ctx[H_U]), int(ctx[H_A]), int(ctx[H_F])  # R_{k,i} in W's scratch
    for j in range(n):
        for k in range(n):
            out[j, k] = 0.0
    for i in range(n):  # V_i and I_i V_i for every body
        v = oVb + 6 * i
        if i == 0:
            for c in range(6):
                ctx[v + c] = 0.0
        else:
            to_body(ctx, i, v - 6, v)
        add_joint(ctx, i, v, dq[i])
        inertia_times(ctx, i, v, oIV + 6 * i)
    for i in range(n):
        v = oVb + 6 * i
        for c in range(6):
            ctx[oR + c] = 0.0
        for k in range(i, -1, -1):
            w = op + 6 * (n * i + k)  # W_i = psi_{k,i}
            if k < i:  # R_{k,i} = R_{k+1,i} + psi_{k+1,i} dq_{k+1}
                s = w + 6
                for c in range(6):
                    ctx[oR + c] = ctx[oR + c] + ctx[s + c] * dq[k + 1]
            for c in range(6):
                ctx[oU + c] = ctx[oR + c] - 0.5 * ctx[v + c]
            motion_cross(ctx, w, oU, oA)
            inertia_times(ctx, i, oA, oF)
            force_cross_half_add(ctx, v, oI + 6 * (n * i + k), oF)
            force_cross_half_add(ctx, w, oIV + 6 * i, oF)
            for j in range(i + 1):
                out[j, k] = out[j, k] + dot6(ctx, op + 6 * (n * i + j), oF)


def gravity_into(ctx, q, phi, out):
    """g(q, phi): (SL) with no velocity and no acceleration."""
    ensure_kinematics(ctx, q)
    set_parameters(ctx, phi)
    n = int(ctx[H_N])
    oA, oF, op = int(ctx[H_A]), int(ctx[H_F]), int(ctx[H_PSI])
    og = int(ctx[H_GRAV])
    for j in range(n):
        out[j] = 0.0
    for c in range(3):
        ctx[oA + c] = 0.0
        ctx[oA + 3 + c] = -ctx[og + c]
    for i in range(n):
        to_body(ctx, i, oA, oA)
        inertia_times(ctx, i, oA, oF)
        for j in range(i + 1):
            out[j] = out[j] + dot6(ctx, op + 6 * (n * i + j), oF)


def _through_G(ctx, out):
    """out = Yf G: ``out[j, d] = sum of c Yf[j, f]`` over G's triples (f, d, c) of column d, a copy of Yf's column f
    when that is all (a base parameter); Yf in ctx, n x 10 n, row j 0 on the bodies before j."""
    n, m = int(ctx[H_N]), int(ctx[H_M])
    oc, os_, osel, oy = int(ctx[H_GCOL]), int(ctx[H_GSTART]), int(ctx[H_GSEL]), int(ctx[H_YF])
    w = 10 * n
    for j in range(n):
        r = oy + w * j
        for d in range(m):
            f = ctx[osel + d]
            if f >= 0.0:
                out[j, d] = ctx[r + int(f)]
            else:
                acc = 0.0
                for t in range(int(ctx[os_ + d]), int(ctx[os_ + d + 1])):
                    acc += ctx[oc + 2 * t + 1] * ctx[r + int(ctx[oc + 2 * t])]
                out[j, d] = acc


def slotine_li_body_matrix(ctx):
    """ctx's Phi (39 numbers): the nonzero blocks of body i's ``Phi_i`` (``f_i = Phi_i pi_i``) from the current A, V, W.

    Layout: ``cm`` (3: m's lower block), ``Ht`` (3 x 3, h's upper block), ``Hb`` (3 x 3, h's lower), ``It`` (3 x 6, Ib's
    upper block, columns Ixx, Ixy, Iyy, Ixz, Iyz, Izz); all row-major."""
    oV, oW, oA, oP = int(ctx[H_V]), int(ctx[H_W]), int(ctx[H_A]), int(ctx[H_PHI])
    awx, awy, awz, avx, avy, avz = ctx[oA], ctx[oA + 1], ctx[oA + 2], ctx[oA + 3], ctx[oA + 4], ctx[oA + 5]
    pwx, pwy, pwz, pvx, pvy, pvz = ctx[oV], ctx[oV + 1], ctx[oV + 2], ctx[oV + 3], ctx[oV + 4], ctx[oV + 5]
    qwx, qwy, qwz, qvx, qvy, qvz = ctx[oW], ctx[oW + 1], ctx[oW + 2], ctx[oW + 3], ctx[oW + 4], ctx[oW + 5]
    # cm = a_v + 1/2 (w_V x v_W + w_W x v_V)
    ctx[oP] = avx + 0.5 * ((pwy * qvz - pwz * qvy) + (qwy * pvz - qwz * pvy))
    ctx[oP + 1] = avy + 0.5 * ((pwz * qvx - pwx * qvz) + (qwz * pvx - qwx * pvz))
    ctx[oP + 2] = avz + 0.5 * ((pwx * qvy - pwy * qvx) + (qwx * pvy - qwy * pvx))
    # Ht = -[a_v] + 1/2 (w_W v_V' - v_W w_V' - v_V w_W' + w_V v_W');  Hb = [a_w] + 1/2 (w_W w_V' + w_V w_W') - (w_V.w_W) 1
    wV = (pwx, pwy, pwz)
    vV = (pvx, pvy, pvz)
    wW = (qwx, qwy, qwz)
    vW = (qvx, qvy, qvz)
    ww = pwx * qwx + pwy * qwy + pwz * qwz
    for r in range(3):
        for c in range(3):
            ctx[oP + 3 + 3 * r + c] = 0.5 * ((wW[r] * vV[c] - vW[r] * wV[c]) + (wV[r] * vW[c] - vV[r] * wW[c]))
            ctx[oP + 12 + 3 * r + c] = 0.5 * (wW[r] * wV[c] + wV[r] * wW[c])
        ctx[oP + 12 + 4 * r] = ctx[oP + 12 + 4 * r] - ww
    ctx[oP + 4] = ctx[oP + 4] + avz
    ctx[oP + 5] = ctx[oP + 5] - avy
    ctx[oP + 6] = ctx[oP + 6] - avz
    ctx[oP + 8] = ctx[oP + 8] + avx
    ctx[oP + 9] = ctx[oP + 9] + avy
    ctx[oP + 10] = ctx[oP + 10] - avx
    ctx[oP + 13] = ctx[oP + 13] - awz
    ctx[oP + 14] = ctx[oP + 14] + awy
    ctx[oP + 15] = ctx[oP + 15] + awz
    ctx[oP + 17] = ctx[oP + 17] - awx
    ctx[oP + 18] = ctx[oP + 18] - awy
    ctx[oP + 19] = ctx[oP + 19] + awx
    # It's column c: L(a_w)_c + 1/2 (w_V x L(w_W)_c + w_W x L(w_V)_c), L(u)'s columns (ux,0,0) (uy,ux,0) (0,uy,0)
    # (uz,0,ux) (0,uz,uy) (0,0,uz); with x = w_V, y = w_W the cross products' components are
    _it_column(ctx, oP, 0, awx, 0.0, 0.0, pwx, pwy, pwz, qwx, 0.0, 0.0, qwx, qwy, qwz, pwx, 0.0, 0.0)
    _it_column(ctx, oP, 1, awy, awx, 0.0, pwx, pwy, pwz, qwy, qwx, 0.0, qwx, qwy, qwz, pwy, pwx, 0.0)
    _it_column(ctx, oP, 2, 0.0, awy, 0.0, pwx, pwy, pwz, 0.0, qwy, 0.0, qwx, qwy, qwz, 0.0, pwy, 0.0)
    _it_column(ctx, oP, 3, awz, 0.0, awx, pwx, pwy, pwz, qwz, 0.0, qwx, qwx, qwy, qwz, pwz, 0.0, pwx)
    _it_column(ctx, oP, 4, 0.0, awz, awy, pwx, pwy, pwz, 0.0, qwz, qwy, qwx, qwy, qwz, 0.0, pwz, pwy)
    _it_column(ctx, oP, 5, 0.0, 0.0, awz, pwx, pwy, pwz, 0.0, 0.0, qwz, qwx, qwy, qwz, 0.0, 0.0, pwz)


def _it_column(ctx, oP, c, lax, lay, laz, x1, y1, z1, l1x, l1y, l1z, x2, y2, z2, l2x, l2y, l2z):
    """It's column c: ``la + 1/2 ((x1, y1, z1) x l1 + (x2, y2, z2) x l2)``."""
    ctx[oP + 21 + c] = lax + 0.5 * ((y1 * l1z - z1 * l1y) + (y2 * l2z - z2 * l2y))
    ctx[oP + 27 + c] = lay + 0.5 * ((z1 * l1x - x1 * l1z) + (z2 * l2x - x2 * l2z))
    ctx[oP + 33 + c] = laz + 0.5 * ((x1 * l1y - y1 * l1x) + (x2 * l2y - y2 * l2x))


def regressor_into(ctx, q, dq, dqr, ddqr, out):
    """Y1(q, dq, dqr, ddqr) with Y1 phi = M ddqr + C(q, dq) dqr + g: the rows ``psi_{j,i}' Phi_i`` of (SL), through G."""
    n = int(ctx[H_N])
    op, oy, oP = int(ctx[H_PSI]), int(ctx[H_YF]), int(ctx[H_PHI])
    ensure_kinematics(ctx, q)
    for i in range(n):
        _propagate(ctx, i, dq, dqr, ddqr, True)
        slotine_li_body_matrix(ctx)
        for j in range(i + 1):
            s = op + 6 * (n * i + j)
            orow = oy + 10 * (n * j + i)
            pwx, pwy, pwz, pvx, pvy, pvz = ctx[s], ctx[s + 1], ctx[s + 2], ctx[s + 3], ctx[s + 4], ctx[s + 5]
            ctx[orow] = (pvx * ctx[oP] + pvy * ctx[oP + 1]) + pvz * ctx[oP + 2]
            for c in range(3):
                ctx[orow + 1 + c] = (((pwx * ctx[oP + 3 + c] + pwy * ctx[oP + 6 + c]) + pwz * ctx[oP + 9 + c])
                                     + ((pvx * ctx[oP + 12 + c] + pvy * ctx[oP + 15 + c]) + pvz * ctx[oP + 18 + c]))
            for c in range(6):
                ctx[orow + 4 + c] = (pwx * ctx[oP + 21 + c] + pwy * ctx[oP + 27 + c]) + pwz * ctx[oP + 33 + c]
    _through_G(ctx, out)


def inertia_regressor_into(ctx, q, x, out):
    """Y2(q, x) with Y2 dphi = M(q, dphi) x: rows ``beta(psi_{j,i}, A_i)`` with A from x alone."""
    n = int(ctx[H_N])
    oA, op, oy = int(ctx[H_A]), int(ctx[H_PSI]), int(ctx[H_YF])
    ensure_kinematics(ctx, q)
    for c in range(6):
        ctx[oA + c] = 0.0
    for i in range(n):
        to_body(ctx, i, oA, oA)
        add_joint(ctx, i, oA, x[i])
        awx, awy, awz, avx, avy, avz = ctx[oA], ctx[oA + 1], ctx[oA + 2], ctx[oA + 3], ctx[oA + 4], ctx[oA + 5]
        for j in range(i + 1):
            s = op + 6 * (n * i + j)
            pwx, pwy, pwz, pvx, pvy, pvz = ctx[s], ctx[s + 1], ctx[s + 2], ctx[s + 3], ctx[s + 4], ctx[s + 5]
            orow = oy + 10 * (n * j + i)
            # beta(psi, A): m  pv.av;  h  av x pw + pv x aw;  Ib  the symmetric products of pw, aw
            ctx[orow] = (pvx * avx + pvy * avy) + pvz * avz
            ctx[orow + 1] = (avy * pwz - avz * pwy) + (pvy * awz - pvz * awy)
            ctx[orow + 2] = (avz * pwx - avx * pwz) + (pvz * awx - pvx * awz)
            ctx[orow + 3] = (avx * pwy - avy * pwx) + (pvx * awy - pvy * awx)
            ctx[orow + 4] = pwx * awx
            ctx[orow + 5] = pwx * awy + pwy * awx
            ctx[orow + 6] = pwy * awy
            ctx[orow + 7] = pwx * awz + pwz * awx
            ctx[orow + 8] = pwy * awz + pwz * awy
            ctx[orow + 9] = pwz * awz
    _through_G(ctx, out)


def slotine_li_into(ctx, q, dq, dqr, ddqr, phi, out):
    """out = M ddqr + C(q, dq) dqr + g at phi, by (SL) directly (what Y1 phi equals; used by tests and the plant)."""
    ensure_kinematics(ctx, q)
    set_parameters(ctx, phi)
    slotine_li_torque(ctx, dq, dqr, ddqr, True, out)


FUNCTIONS = {"mass_matrix": mass_matrix_into, "coriolis_matrix": coriolis_matrix_into, "gravity": gravity_into,
             "regressor": regressor_into, "inertia_regressor": inertia_regressor_into}
