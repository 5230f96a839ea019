"""The recursive Newton-Euler form of a serial chain's dynamics and of its Slotine-Li regressor, over the robot as data.

Every function here takes the robot as one float64 array ``ctx`` (its layout: :func:`context_layout`; built by
:mod:`tvadapt.models.urdf_chain`) and writes into ``out``. They are plain functions of floats and arrays, so the very
same code runs by Python and compiled by numba once per installation, for every robot
(:mod:`tvadapt.engine.models` compiles them as C functions taking ``ctx`` as their first argument). ``ctx`` also
holds the functions' scratch space, so nothing is allocated per call (a model is therefore not for two threads at once).

**Spatial algebra.** Body i's frame is its joint's frame after the joint's motion (URDF: the child link's frame).
A motion vector is ``u = [w; v]`` (angular; linear velocity of the point at the frame's origin), a force
``F = [n; f]``. With ``E`` the rotation from the parent's coordinates to body i's and ``r`` the body's origin in the
parent's coordinates, a parent motion vector is ``X u = [E w; E (v + w x r)]`` in body coordinates. The cross products
are ``u1 x u2 = [w1 x w2; w1 x v2 + v1 x w2]`` and ``u x* F = [w x n + v x f; w x f]``. A body's inertia about its frame's
origin is linear in its ten parameters ``pi = [m, hx, hy, hz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` (mass, first moment
``h = m c``, rotational inertia about the origin; Pinocchio's order): ``I u = [Ib w + h x v; m v - h x w]``.
The joint's motion subspace is ``S = [a; 0]`` (revolute about the unit axis a) or ``[0; a]`` (prismatic).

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

**The regressor.** Every term of (SL) is linear in each body's ``pi_i``. With the inertia's bilinear form
``u1' I u2 = beta(u1, u2) . pi`` (``beta``: m ``v1.v2``; h ``v2 x w1 + v1 x w2``; Ib the symmetric products of w1, w2) and
``psi . (u x* F) = -(u x psi) . F``, joint j's row on body i's ten parameters is

    Y1[j, i] = beta(psi_{j,i}, A_i) - 1/2 beta(V_i x psi_{j,i}, W_i) - 1/2 beta(W_i x psi_{j,i}, V_i)   (i >= j)

and ``Y2[j, i] = beta(psi_{j,i}, A_i)`` with A from ``x`` alone (no velocity, no gravity): ``Y2 dphi = M(q, dphi) x``.
``M[j, k] = sum_{i >= j, k} psi_{j,i}' I_i psi_{k,i}``; ``C(q, dq)``'s column k is (SL) with ``dqr = e_k``, no
acceleration and no gravity; ``g`` is (SL) with no velocity and no acceleration.

**The model's parameters.** The full vector ``Pi`` (10 n) maps to the model's ``phi`` (m) through a sparse matrix
``G`` stored as triples ``(full index, model index, coefficient)``: ``Y_model = Y_full G`` and the full parameters seen
by M, C, g are ``Pi = G phi`` (the base parameters select columns; a payload column is a combination of the last
body's ten). All of it is linear in Pi, so ``Pi = G phi`` needs no physical consistency (a regrouped mass may be
negative).

Every operation is a scalar one in a fixed order (no ``@``, no fastmath), so numba and Python give the same bits.
"""

from __future__ import annotations

import numpy as np

# ctx header: [length, n, m, nnz, then offsets of:]
H_LEN, H_N, H_M, H_NNZ = 0, 1, 2, 3
H_JOINT, H_GRAV, H_TRIP, H_TSTART, H_E, H_R, H_PSI, H_PI, H_V, H_W, H_A, H_ROW, H_TMP, H_F, H_VALL = range(4, 19)
HEADER = 19
JOINT_RECORD = 16  # type (0 revolute, 1 prismatic), axis (3), R (3x3 row-major: the joint frame in the parent's), p (3)
REVOLUTE, PRISMATIC = 0.0, 1.0


def context_layout(n: int, m: int, nnz: int) -> dict:
    """The offsets of ctx's sections for n joints, m model parameters and nnz triples of G; ``"length"`` the total."""
    sizes = [("joint", JOINT_RECORD * n), ("grav", 3), ("trip", 3 * nnz), ("tstart", n + 1), ("E", 9 * n),
             ("r", 3 * n), ("psi", 6 * n * n), ("pi", 10 * n), ("V", 6), ("W", 6), ("A", 6), ("row", 10), ("tmp", 12),
             ("F", 6), ("Vall", 6 * n)]
    off, at = {}, HEADER
    for name, size in sizes:
        off[name] = at
        at += size
    off["length"] = at
    return off


def make_context(joint_type, axis, R, p, gravity, triples, m: int) -> np.ndarray:
    """ctx for joints (type, unit axis, placement R, p in the parent body's frame), gravity (base frame) and G."""
    n = len(joint_type)
    trip = sorted((int(f), int(d), float(c)) for f, d, c in triples)
    off = context_layout(n, m, len(trip))
    ctx = np.zeros(off["length"])
    ctx[H_LEN], ctx[H_N], ctx[H_M], ctx[H_NNZ] = off["length"], n, m, len(trip)
    for h, name in zip(range(H_JOINT, H_VALL + 1), ("joint", "grav", "trip", "tstart", "E", "r", "psi", "pi", "V", "W",
                                                     "A", "row", "tmp", "F", "Vall"), strict=True):
        ctx[h] = off[name]
    for i in range(n):
        b = off["joint"] + JOINT_RECORD * i
        ctx[b] = joint_type[i]
        ctx[b + 1: b + 4] = axis[i]
        ctx[b + 4: b + 13] = np.asarray(R[i], float).reshape(9)
        ctx[b + 13: b + 16] = p[i]
    ctx[off["grav"]: off["grav"] + 3] = gravity
    for t, (f, d, c) in enumerate(trip):
        ctx[off["trip"] + 3 * t: off["trip"] + 3 * t + 3] = (f, d, c)
    for i in range(n + 1):  # the first triple of body i (its full indices 10 i .. 10 i + 9)
        ctx[off["tstart"] + i] = sum(1 for f, _, _ in trip if f < 10 * i)
    return ctx


# --------------------------------------------------------------------------------------------
# kinematics: E_i, r_i and psi_{j,i} at q
# --------------------------------------------------------------------------------------------

def kinematics(ctx, q):
    """Each body's (E, r) at ``q`` and every ``psi_{j,i}`` (j <= i), into ctx's scratch."""
    n = int(ctx[H_N])
    oj, oE, orr, op, ot = int(ctx[H_JOINT]), int(ctx[H_E]), int(ctx[H_R]), int(ctx[H_PSI]), int(ctx[H_TMP])
    for i in range(n):
        b = oj + JOINT_RECORD * i
        ax, ay, az = ctx[b + 1], ctx[b + 2], ctx[b + 3]
        e = oE + 9 * i
        rr = orr + 3 * i
        if ctx[b] == REVOLUTE:
            c = np.cos(q[i])
            s = np.sin(q[i])
            t = 1.0 - c
            # Rodrigues: K = Rot(a, q), row-major, into tmp
            ctx[ot + 0] = c + t * ax * ax
            ctx[ot + 1] = t * ax * ay - s * az
            ctx[ot + 2] = t * ax * az + s * ay
            ctx[ot + 3] = t * ax * ay + s * az
            ctx[ot + 4] = c + t * ay * ay
            ctx[ot + 5] = t * ay * az - s * ax
            ctx[ot + 6] = t * ax * az - s * ay
            ctx[ot + 7] = t * ay * az + s * ax
            ctx[ot + 8] = c + t * az * az
            # E = (R K)^T: E[r, c] = sum_k R[c, k] K[k, r]
            for r in range(3):
                for cc in range(3):
                    ctx[e + 3 * r + cc] = (ctx[b + 4 + 3 * cc] * ctx[ot + r] + ctx[b + 5 + 3 * cc] * ctx[ot + 3 + r]
                                           + ctx[b + 6 + 3 * cc] * ctx[ot + 6 + r])
            for k in range(3):
                ctx[rr + k] = ctx[b + 13 + k]
        else:
            for r in range(3):
                for cc in range(3):
                    ctx[e + 3 * r + cc] = ctx[b + 4 + 3 * cc + r]
            for k in range(3):  # p + q R a
                ctx[rr + k] = ctx[b + 13 + k] + q[i] * (ctx[b + 4 + 3 * k] * ax + ctx[b + 5 + 3 * k] * ay
                                                        + ctx[b + 6 + 3 * k] * az)
        # psi_{j,i} = X_i psi_{j,i-1} (j < i), psi_{i,i} = S_i
        for j in range(i):
            to_body(ctx, i, op + 6 * (n * (i - 1) + j), op + 6 * (n * i + j))
        d = op + 6 * (n * i + i)
        for k in range(6):
            ctx[d + k] = 0.0
        if ctx[b] == REVOLUTE:
            ctx[d], ctx[d + 1], ctx[d + 2] = ax, ay, az
        else:
            ctx[d + 3], ctx[d + 4], ctx[d + 5] = ax, ay, az


def to_body(ctx, i, src, dst):
    """ctx[dst:dst+6] = X_i ctx[src:src+6] (a motion vector from the parent's coordinates into body i's)."""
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
    k0 = dst if ctx[b] == REVOLUTE else dst + 3
    ctx[k0] = ctx[k0] + ctx[b + 1] * rate
    ctx[k0 + 1] = ctx[k0 + 1] + ctx[b + 2] * rate
    ctx[k0 + 2] = ctx[k0 + 2] + ctx[b + 3] * rate


def cross_joint_half(ctx, i, u, rate, dst):
    """ctx[dst:dst+6] += 1/2 u x (S_i rate), u a motion vector at offset u."""
    b = int(ctx[H_JOINT]) + JOINT_RECORD * i
    sx, sy, sz = 0.5 * rate * ctx[b + 1], 0.5 * rate * ctx[b + 2], 0.5 * rate * ctx[b + 3]
    wx, wy, wz = ctx[u], ctx[u + 1], ctx[u + 2]
    if ctx[b] == REVOLUTE:  # [w x s; v x s]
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


def beta_add(ctx, u1, u2, scale, dst):
    """ctx[dst:dst+10] += scale * beta(u1, u2): the coefficients of pi in u1' I u2."""
    w1x, w1y, w1z, v1x, v1y, v1z = ctx[u1], ctx[u1 + 1], ctx[u1 + 2], ctx[u1 + 3], ctx[u1 + 4], ctx[u1 + 5]
    w2x, w2y, w2z, v2x, v2y, v2z = ctx[u2], ctx[u2 + 1], ctx[u2 + 2], ctx[u2 + 3], ctx[u2 + 4], ctx[u2 + 5]
    ctx[dst] = ctx[dst] + scale * (v1x * v2x + v1y * v2y + v1z * v2z)
    ctx[dst + 1] = ctx[dst + 1] + scale * ((v2y * w1z - v2z * w1y) + (v1y * w2z - v1z * w2y))
    ctx[dst + 2] = ctx[dst + 2] + scale * ((v2z * w1x - v2x * w1z) + (v1z * w2x - v1x * w2z))
    ctx[dst + 3] = ctx[dst + 3] + scale * ((v2x * w1y - v2y * w1x) + (v1x * w2y - v1y * w2x))
    ctx[dst + 4] = ctx[dst + 4] + scale * (w1x * w2x)
    ctx[dst + 5] = ctx[dst + 5] + scale * (w1x * w2y + w1y * w2x)
    ctx[dst + 6] = ctx[dst + 6] + scale * (w1y * w2y)
    ctx[dst + 7] = ctx[dst + 7] + scale * (w1x * w2z + w1z * w2x)
    ctx[dst + 8] = ctx[dst + 8] + scale * (w1y * w2z + w1z * w2y)
    ctx[dst + 9] = ctx[dst + 9] + scale * (w1z * w2z)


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


def scatter_parameters(ctx, phi):
    """ctx's full parameters Pi = G phi."""
    n, nnz = int(ctx[H_N]), int(ctx[H_NNZ])
    opi, otr = int(ctx[H_PI]), int(ctx[H_TRIP])
    for k in range(10 * n):
        ctx[opi + k] = 0.0
    for t in range(nnz):
        f = int(ctx[otr + 3 * t])
        d = int(ctx[otr + 3 * t + 1])
        ctx[opi + f] = ctx[opi + f] + ctx[otr + 3 * t + 2] * phi[d]


def _propagate(ctx, i, dq, dqr, ddqr, gravity):
    """V, W and A of body i from body i-1's (in place), as in (SL); the base's A is -g when ``gravity``."""
    oV, oW, oA = int(ctx[H_V]), int(ctx[H_W]), int(ctx[H_A])
    ot = int(ctx[H_TMP])
    if i == 0:
        og = int(ctx[H_GRAV])
        for k in range(6):
            ctx[oV + k] = 0.0
            ctx[oW + k] = 0.0
            ctx[oA + k] = 0.0
        if gravity:
            for k in range(3):
                ctx[oA + 3 + k] = -ctx[og + k]
    to_body(ctx, i, oV, ot)
    to_body(ctx, i, oW, ot + 6)
    for k in range(6):
        ctx[oV + k] = ctx[ot + k]
        ctx[oW + k] = ctx[ot + 6 + k]
    to_body(ctx, i, oA, ot)
    for k in range(6):
        ctx[oA + k] = ctx[ot + k]
    add_joint(ctx, i, oV, dq[i])
    add_joint(ctx, i, oW, dqr[i])
    add_joint(ctx, i, oA, ddqr[i])
    cross_joint_half(ctx, i, oV, dqr[i], oA)
    cross_joint_half(ctx, i, oW, dq[i], oA)


def slotine_li_torque(ctx, dq, dqr, ddqr, gravity, out):
    """out = M ddqr + C(q, dq) dqr (+ g when ``gravity``), (SL), at the q of the last :func:`kinematics`, for Pi."""
    n = int(ctx[H_N])
    oV, oW, oA, oF, ot, op = int(ctx[H_V]), int(ctx[H_W]), int(ctx[H_A]), int(ctx[H_F]), int(ctx[H_TMP]), int(ctx[H_PSI])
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
            s = op + 6 * (n * i + j)
            acc = 0.0
            for k in range(6):
                acc += ctx[s + k] * ctx[oF + k]
            out[j] = out[j] + acc


# --------------------------------------------------------------------------------------------
# the model contract's five functions, in their _into form (ctx first, out last)
# --------------------------------------------------------------------------------------------

def mass_matrix_into(ctx, q, phi, out):
    """M(q, phi): ``M[j, k] = sum_{i >= j, k} psi_{j,i}' I_i psi_{k,i}``."""
    n = int(ctx[H_N])
    op, ot = int(ctx[H_PSI]), int(ctx[H_TMP])
    kinematics(ctx, q)
    scatter_parameters(ctx, phi)
    for j in range(n):
        for k in range(n):
            out[j, k] = 0.0
    for i in range(n):
        for k in range(i + 1):
            inertia_times(ctx, i, op + 6 * (n * i + k), ot)
            for j in range(k + 1):
                s = op + 6 * (n * i + j)
                acc = 0.0
                for c in range(6):
                    acc += ctx[s + c] * ctx[ot + c]
                out[j, k] = out[j, k] + acc
    for k in range(n):
        for j in range(k):
            out[k, j] = out[j, k]


def coriolis_matrix_into(ctx, q, dq, phi, out):
    """The Christoffel C(q, dq, phi): column k is (SL) with dqr = e_k, no acceleration and no gravity.

    With dqr = e_k, W_i = psi_{k,i} for i >= k and 0 before, and the bodies before k have A_i = 0 and f_i = 0; V_i
    is the same for every column (computed once)."""
    n = int(ctx[H_N])
    oV, oA, oF, ot, op, oVall = int(ctx[H_V]), int(ctx[H_A]), int(ctx[H_F]), int(ctx[H_TMP]), int(ctx[H_PSI]), int(ctx[H_VALL])
    kinematics(ctx, q)
    scatter_parameters(ctx, phi)
    for k in range(n):
        for j in range(n):
            out[j, k] = 0.0
    for c in range(6):
        ctx[oV + c] = 0.0
    for i in range(n):  # V_i for every body
        to_body(ctx, i, oV, ot)
        for c in range(6):
            ctx[oV + c] = ctx[ot + c]
        add_joint(ctx, i, oV, dq[i])
        for c in range(6):
            ctx[oVall + 6 * i + c] = ctx[oV + c]
    for k in range(n):
        for c in range(6):
            ctx[oA + c] = 0.0
        for i in range(k, n):
            v = oVall + 6 * i
            w = op + 6 * (n * i + k)  # W_i = psi_{k,i}
            if i > k:
                to_body(ctx, i, oA, ot)
                for c in range(6):
                    ctx[oA + c] = ctx[ot + c]
            cross_joint_half(ctx, i, v, 1.0 if i == k else 0.0, oA)
            cross_joint_half(ctx, i, w, dq[i], oA)
            inertia_times(ctx, i, oA, oF)
            inertia_times(ctx, i, w, ot)
            force_cross_half_add(ctx, v, ot, oF)
            inertia_times(ctx, i, v, ot)
            force_cross_half_add(ctx, w, ot, oF)
            for j in range(i + 1):
                s = op + 6 * (n * i + j)
                acc = 0.0
                for c in range(6):
                    acc += ctx[s + c] * ctx[oF + c]
                out[j, k] = out[j, k] + acc


def gravity_into(ctx, q, phi, out):
    """g(q, phi): (SL) with no velocity and no acceleration."""
    kinematics(ctx, q)
    scatter_parameters(ctx, phi)
    n = int(ctx[H_N])
    oA, oF, ot, op = int(ctx[H_A]), int(ctx[H_F]), int(ctx[H_TMP]), int(ctx[H_PSI])
    og = int(ctx[H_GRAV])
    for j in range(n):
        out[j] = 0.0
    for c in range(3):
        ctx[oA + c] = 0.0
        ctx[oA + 3 + c] = -ctx[og + c]
    for i in range(n):
        to_body(ctx, i, oA, ot)
        for c in range(6):
            ctx[oA + c] = ctx[ot + c]
        inertia_times(ctx, i, oA, oF)
        for j in range(i + 1):
            s = op + 6 * (n * i + j)
            acc = 0.0
            for c in range(6):
                acc += ctx[s + c] * ctx[oF + c]
            out[j] = out[j] + acc


def _scatter_row(ctx, i, j, out):
    """out[j, d] += c * row[f - 10 i] for G's triples (f, d, c) on body i."""
    ots, otr, orow = int(ctx[H_TSTART]), int(ctx[H_TRIP]), int(ctx[H_ROW])
    for t in range(int(ctx[ots + i]), int(ctx[ots + i + 1])):
        f = int(ctx[otr + 3 * t]) - 10 * i
        d = int(ctx[otr + 3 * t + 1])
        out[j, d] = out[j, d] + ctx[otr + 3 * t + 2] * ctx[orow + f]


def regressor_into(ctx, q, dq, dqr, ddqr, out):
    """Y1(q, dq, dqr, ddqr) with Y1 phi = M ddqr + C(q, dq) dqr + g: the rows of (SL), through G."""
    n, m = int(ctx[H_N]), int(ctx[H_M])
    oV, oW, oA, ot, op, orow = int(ctx[H_V]), int(ctx[H_W]), int(ctx[H_A]), int(ctx[H_TMP]), int(ctx[H_PSI]), int(ctx[H_ROW])
    kinematics(ctx, q)
    for j in range(n):
        for d in range(m):
            out[j, d] = 0.0
    for i in range(n):
        _propagate(ctx, i, dq, dqr, ddqr, True)
        for j in range(i + 1):
            s = op + 6 * (n * i + j)
            for c in range(10):
                ctx[orow + c] = 0.0
            beta_add(ctx, s, oA, 1.0, orow)
            motion_cross(ctx, oV, s, ot)
            beta_add(ctx, ot, oW, -0.5, orow)
            motion_cross(ctx, oW, s, ot)
            beta_add(ctx, ot, oV, -0.5, orow)
            _scatter_row(ctx, i, j, out)


def inertia_regressor_into(ctx, q, x, out):
    """Y2(q, x) with Y2 dphi = M(q, dphi) x: rows ``beta(psi_{j,i}, A_i)`` with A from x alone."""
    n, m = int(ctx[H_N]), int(ctx[H_M])
    oA, ot, op, orow = int(ctx[H_A]), int(ctx[H_TMP]), int(ctx[H_PSI]), int(ctx[H_ROW])
    kinematics(ctx, q)
    for j in range(n):
        for d in range(m):
            out[j, d] = 0.0
    for c in range(6):
        ctx[oA + c] = 0.0
    for i in range(n):
        to_body(ctx, i, oA, ot)
        for c in range(6):
            ctx[oA + c] = ctx[ot + c]
        add_joint(ctx, i, oA, x[i])
        for j in range(i + 1):
            s = op + 6 * (n * i + j)
            for c in range(10):
                ctx[orow + c] = 0.0
            beta_add(ctx, s, oA, 1.0, orow)
            _scatter_row(ctx, i, j, out)


def slotine_li_into(ctx, q, dq, dqr, ddqr, phi, out):
    """out = M ddqr + C(q, dq) dqr + g at phi, by (SL) directly (what Y1 phi equals; used by tests and the plant)."""
    kinematics(ctx, q)
    scatter_parameters(ctx, phi)
    slotine_li_torque(ctx, dq, dqr, ddqr, True, out)


FUNCTIONS = {"mass_matrix": mass_matrix_into, "coriolis_matrix": coriolis_matrix_into, "gravity": gravity_into,
             "regressor": regressor_into, "inertia_regressor": inertia_regressor_into}
