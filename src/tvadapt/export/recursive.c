/* The recursive Slotine-Li regressor of a serial chain over the robot as data (ctx): a transcription of
 * tvadapt.models._recursive (regressor_into, inertia_regressor_into and what they call), statement by statement in
 * the same order of floating-point operations. ctx (the robot, its scratch space and caches) is the caller's: a copy
 * in the state struct, made by <prefix>_init from the exported constants. */

/* the ctx layout's constants (TVA_H_*, TVA_J_*, ...) are generated from tvadapt.models._recursive's, above */

#define TVA_I(x) ((long long)(x))

static int tva_same(double a, double b) { return a == b && copysign(1.0, a) == copysign(1.0, b); }

static void tva_to_body(double *ctx, long long i, long long src, long long dst) {
    const long long e = TVA_I(ctx[TVA_H_E]) + 9 * i, rr = TVA_I(ctx[TVA_H_R]) + 3 * i;
    const double rx = ctx[rr], ry = ctx[rr + 1], rz = ctx[rr + 2];
    const double wx = ctx[src], wy = ctx[src + 1], wz = ctx[src + 2];
    const double vx = ctx[src + 3] + (wy * rz - wz * ry);
    const double vy = ctx[src + 4] + (wz * rx - wx * rz);
    const double vz = ctx[src + 5] + (wx * ry - wy * rx);
    long long k;
    for (k = 0; k < 3; k++) {
        ctx[dst + k] = ctx[e + 3 * k] * wx + ctx[e + 3 * k + 1] * wy + ctx[e + 3 * k + 2] * wz;
        ctx[dst + 3 + k] = ctx[e + 3 * k] * vx + ctx[e + 3 * k + 1] * vy + ctx[e + 3 * k + 2] * vz;
    }
}

static void tva_kinematics(double *ctx, const double *q) {
    const long long n = TVA_I(ctx[TVA_H_N]);
    const long long oj = TVA_I(ctx[TVA_H_JOINT]), oE = TVA_I(ctx[TVA_H_E]), orr = TVA_I(ctx[TVA_H_R]), op = TVA_I(ctx[TVA_H_PSI]);
    long long i, j, k;
    for (i = 0; i < n; i++) {
        const long long b = oj + TVA_JOINT_RECORD * i, e = oE + 9 * i, rr = orr + 3 * i;
        const double ax = ctx[b + TVA_J_AXIS], ay = ctx[b + TVA_J_AXIS + 1], az = ctx[b + TVA_J_AXIS + 2];
        long long d;
        if (ctx[b + TVA_J_TYPE] == TVA_REVOLUTE) {
            const double s = sin(q[i]), t = 1.0 - cos(q[i]);
            for (k = 0; k < 9; k++) ctx[e + k] = ctx[b + TVA_J_E0 + k] + s * ctx[b + TVA_J_E1 + k] + t * ctx[b + TVA_J_E2 + k];
            for (k = 0; k < 3; k++) ctx[rr + k] = ctx[b + TVA_J_P + k];
        } else {
            for (k = 0; k < 9; k++) ctx[e + k] = ctx[b + TVA_J_E0 + k];
            for (k = 0; k < 3; k++)
                ctx[rr + k] = ctx[b + TVA_J_P + k] + q[i] * (ctx[b + TVA_J_R + 3 * k] * ax + ctx[b + TVA_J_R + 3 * k + 1] * ay +
                                                             ctx[b + TVA_J_R + 3 * k + 2] * az);
        }
        for (j = 0; j < i; j++) tva_to_body(ctx, i, op + 6 * (n * (i - 1) + j), op + 6 * (n * i + j));
        d = op + 6 * (n * i + i);
        for (k = 0; k < 6; k++) ctx[d + k] = 0.0;
        if (ctx[b + TVA_J_TYPE] == TVA_REVOLUTE) {
            ctx[d] = ax;
            ctx[d + 1] = ay;
            ctx[d + 2] = az;
        } else {
            ctx[d + 3] = ax;
            ctx[d + 4] = ay;
            ctx[d + 5] = az;
        }
    }
}

static void tva_ensure_kinematics(double *ctx, const double *q) {
    const long long n = TVA_I(ctx[TVA_H_N]), ofl = TVA_I(ctx[TVA_H_FLAGS]), ok = TVA_I(ctx[TVA_H_QKEY]);
    long long i;
    if (ctx[ofl + TVA_F_KIN] == 1.0) {
        int same = 1;
        for (i = 0; i < n; i++) {
            if (!tva_same(q[i], ctx[ok + i])) {
                same = 0;
                break;
            }
        }
        if (same) return;
    }
    tva_kinematics(ctx, q);
    for (i = 0; i < n; i++) ctx[ok + i] = q[i];
    ctx[ofl + TVA_F_KIN] = 1.0;
    ctx[ofl + TVA_F_IPSI] = 0.0;
}

static void tva_add_joint(double *ctx, long long i, long long dst, double rate) {
    const long long b = TVA_I(ctx[TVA_H_JOINT]) + TVA_JOINT_RECORD * i;
    const long long k0 = ctx[b + TVA_J_TYPE] == TVA_REVOLUTE ? dst : dst + 3;
    ctx[k0] = ctx[k0] + ctx[b + TVA_J_AXIS] * rate;
    ctx[k0 + 1] = ctx[k0 + 1] + ctx[b + TVA_J_AXIS + 1] * rate;
    ctx[k0 + 2] = ctx[k0 + 2] + ctx[b + TVA_J_AXIS + 2] * rate;
}

static void tva_cross_joint_half(double *ctx, long long i, long long u, double rate, long long dst) {
    const long long b = TVA_I(ctx[TVA_H_JOINT]) + TVA_JOINT_RECORD * i;
    const double sx = 0.5 * rate * ctx[b + TVA_J_AXIS], sy = 0.5 * rate * ctx[b + TVA_J_AXIS + 1],
                 sz = 0.5 * rate * ctx[b + TVA_J_AXIS + 2];
    const double wx = ctx[u], wy = ctx[u + 1], wz = ctx[u + 2];
    if (ctx[b + TVA_J_TYPE] == TVA_REVOLUTE) {
        const double vx = ctx[u + 3], vy = ctx[u + 4], vz = ctx[u + 5];
        ctx[dst] = ctx[dst] + (wy * sz - wz * sy);
        ctx[dst + 1] = ctx[dst + 1] + (wz * sx - wx * sz);
        ctx[dst + 2] = ctx[dst + 2] + (wx * sy - wy * sx);
        ctx[dst + 3] = ctx[dst + 3] + (vy * sz - vz * sy);
        ctx[dst + 4] = ctx[dst + 4] + (vz * sx - vx * sz);
        ctx[dst + 5] = ctx[dst + 5] + (vx * sy - vy * sx);
    } else {
        ctx[dst + 3] = ctx[dst + 3] + (wy * sz - wz * sy);
        ctx[dst + 4] = ctx[dst + 4] + (wz * sx - wx * sz);
        ctx[dst + 5] = ctx[dst + 5] + (wx * sy - wy * sx);
    }
}

static void tva_propagate(double *ctx, long long i, const double *dq, const double *dqr, const double *ddqr, int gravity) {
    const long long oV = TVA_I(ctx[TVA_H_V]), oW = TVA_I(ctx[TVA_H_W]), oA = TVA_I(ctx[TVA_H_A]);
    long long k;
    if (i == 0) {
        const long long og = TVA_I(ctx[TVA_H_GRAV]);
        for (k = 0; k < 6; k++) {
            ctx[oV + k] = 0.0;
            ctx[oW + k] = 0.0;
            ctx[oA + k] = 0.0;
        }
        if (gravity)
            for (k = 0; k < 3; k++) ctx[oA + 3 + k] = -ctx[og + k];
    }
    tva_to_body(ctx, i, oV, oV);
    tva_to_body(ctx, i, oW, oW);
    tva_to_body(ctx, i, oA, oA);
    tva_add_joint(ctx, i, oV, dq[i]);
    tva_add_joint(ctx, i, oW, dqr[i]);
    tva_add_joint(ctx, i, oA, ddqr[i]);
    tva_cross_joint_half(ctx, i, oV, dqr[i], oA);
    tva_cross_joint_half(ctx, i, oW, dq[i], oA);
}

/* out = Yf G (n x m) */
static void tva_through_G(double *ctx, double *out) {
    const long long n = TVA_I(ctx[TVA_H_N]), m = TVA_I(ctx[TVA_H_M]);
    const long long oc = TVA_I(ctx[TVA_H_GCOL]), os_ = TVA_I(ctx[TVA_H_GSTART]), osel = TVA_I(ctx[TVA_H_GSEL]), oy = TVA_I(ctx[TVA_H_YF]);
    const long long w = 10 * n;
    long long j, d, t;
    for (j = 0; j < n; j++) {
        const long long r = oy + w * j;
        for (d = 0; d < m; d++) {
            const double f = ctx[osel + d];
            if (f >= 0.0) {
                out[j * m + d] = ctx[r + TVA_I(f)];
            } else {
                double acc = 0.0;
                for (t = TVA_I(ctx[os_ + d]); t < TVA_I(ctx[os_ + d + 1]); t++) acc += ctx[oc + 2 * t + 1] * ctx[r + TVA_I(ctx[oc + 2 * t])];
                out[j * m + d] = acc;
            }
        }
    }
}

static void tva_it_column(double *ctx, long long oP, long long c, double lax, double lay, double laz, double x1, double y1,
                          double z1, double l1x, double l1y, double l1z, double x2, double y2, double z2, double l2x, double l2y,
                          double l2z) {
    ctx[oP + 21 + c] = lax + 0.5 * ((y1 * l1z - z1 * l1y) + (y2 * l2z - z2 * l2y));
    ctx[oP + 27 + c] = lay + 0.5 * ((z1 * l1x - x1 * l1z) + (z2 * l2x - x2 * l2z));
    ctx[oP + 33 + c] = laz + 0.5 * ((x1 * l1y - y1 * l1x) + (x2 * l2y - y2 * l2x));
}

static void tva_slotine_li_body_matrix(double *ctx) {
    const long long oV = TVA_I(ctx[TVA_H_V]), oW = TVA_I(ctx[TVA_H_W]), oA = TVA_I(ctx[TVA_H_A]), oP = TVA_I(ctx[TVA_H_PHI]);
    const double awx = ctx[oA], awy = ctx[oA + 1], awz = ctx[oA + 2], avx = ctx[oA + 3], avy = ctx[oA + 4], avz = ctx[oA + 5];
    const double pwx = ctx[oV], pwy = ctx[oV + 1], pwz = ctx[oV + 2], pvx = ctx[oV + 3], pvy = ctx[oV + 4], pvz = ctx[oV + 5];
    const double qwx = ctx[oW], qwy = ctx[oW + 1], qwz = ctx[oW + 2], qvx = ctx[oW + 3], qvy = ctx[oW + 4], qvz = ctx[oW + 5];
    double wV[3], vV[3], wW[3], vW[3], ww;
    long long r, c;
    ctx[oP] = avx + 0.5 * ((pwy * qvz - pwz * qvy) + (qwy * pvz - qwz * pvy));
    ctx[oP + 1] = avy + 0.5 * ((pwz * qvx - pwx * qvz) + (qwz * pvx - qwx * pvz));
    ctx[oP + 2] = avz + 0.5 * ((pwx * qvy - pwy * qvx) + (qwx * pvy - qwy * pvx));
    wV[0] = pwx, wV[1] = pwy, wV[2] = pwz;
    vV[0] = pvx, vV[1] = pvy, vV[2] = pvz;
    wW[0] = qwx, wW[1] = qwy, wW[2] = qwz;
    vW[0] = qvx, vW[1] = qvy, vW[2] = qvz;
    ww = pwx * qwx + pwy * qwy + pwz * qwz;
    for (r = 0; r < 3; r++) {
        for (c = 0; c < 3; c++) {
            ctx[oP + 3 + 3 * r + c] = 0.5 * ((wW[r] * vV[c] - vW[r] * wV[c]) + (wV[r] * vW[c] - vV[r] * wW[c]));
            ctx[oP + 12 + 3 * r + c] = 0.5 * (wW[r] * wV[c] + wV[r] * wW[c]);
        }
        ctx[oP + 12 + 4 * r] = ctx[oP + 12 + 4 * r] - ww;
    }
    ctx[oP + 4] = ctx[oP + 4] + avz;
    ctx[oP + 5] = ctx[oP + 5] - avy;
    ctx[oP + 6] = ctx[oP + 6] - avz;
    ctx[oP + 8] = ctx[oP + 8] + avx;
    ctx[oP + 9] = ctx[oP + 9] + avy;
    ctx[oP + 10] = ctx[oP + 10] - avx;
    ctx[oP + 13] = ctx[oP + 13] - awz;
    ctx[oP + 14] = ctx[oP + 14] + awy;
    ctx[oP + 15] = ctx[oP + 15] + awz;
    ctx[oP + 17] = ctx[oP + 17] - awx;
    ctx[oP + 18] = ctx[oP + 18] - awy;
    ctx[oP + 19] = ctx[oP + 19] + awx;
    tva_it_column(ctx, oP, 0, awx, 0.0, 0.0, pwx, pwy, pwz, qwx, 0.0, 0.0, qwx, qwy, qwz, pwx, 0.0, 0.0);
    tva_it_column(ctx, oP, 1, awy, awx, 0.0, pwx, pwy, pwz, qwy, qwx, 0.0, qwx, qwy, qwz, pwy, pwx, 0.0);
    tva_it_column(ctx, oP, 2, 0.0, awy, 0.0, pwx, pwy, pwz, 0.0, qwy, 0.0, qwx, qwy, qwz, 0.0, pwy, 0.0);
    tva_it_column(ctx, oP, 3, awz, 0.0, awx, pwx, pwy, pwz, qwz, 0.0, qwx, qwx, qwy, qwz, pwz, 0.0, pwx);
    tva_it_column(ctx, oP, 4, 0.0, awz, awy, pwx, pwy, pwz, 0.0, qwz, qwy, qwx, qwy, qwz, 0.0, pwz, pwy);
    tva_it_column(ctx, oP, 5, 0.0, 0.0, awz, pwx, pwy, pwz, 0.0, 0.0, qwz, qwx, qwy, qwz, 0.0, 0.0, pwz);
}

static void tva_regressor(double *ctx, const double *q, const double *dq, const double *dqr, const double *ddqr, double *out) {
    const long long n = TVA_I(ctx[TVA_H_N]), op = TVA_I(ctx[TVA_H_PSI]), oy = TVA_I(ctx[TVA_H_YF]), oP = TVA_I(ctx[TVA_H_PHI]);
    long long i, j, c;
    tva_ensure_kinematics(ctx, q);
    for (i = 0; i < n; i++) {
        tva_propagate(ctx, i, dq, dqr, ddqr, 1);
        tva_slotine_li_body_matrix(ctx);
        for (j = 0; j < i + 1; j++) {
            const long long s = op + 6 * (n * i + j), orow = oy + 10 * (n * j + i);
            const double pwx = ctx[s], pwy = ctx[s + 1], pwz = ctx[s + 2], pvx = ctx[s + 3], pvy = ctx[s + 4], pvz = ctx[s + 5];
            ctx[orow] = (pvx * ctx[oP] + pvy * ctx[oP + 1]) + pvz * ctx[oP + 2];
            for (c = 0; c < 3; c++)
                ctx[orow + 1 + c] = (((pwx * ctx[oP + 3 + c] + pwy * ctx[oP + 6 + c]) + pwz * ctx[oP + 9 + c]) +
                                     ((pvx * ctx[oP + 12 + c] + pvy * ctx[oP + 15 + c]) + pvz * ctx[oP + 18 + c]));
            for (c = 0; c < 6; c++) ctx[orow + 4 + c] = (pwx * ctx[oP + 21 + c] + pwy * ctx[oP + 27 + c]) + pwz * ctx[oP + 33 + c];
        }
    }
    tva_through_G(ctx, out);
}

static void tva_inertia_regressor(double *ctx, const double *q, const double *x, double *out) {
    const long long n = TVA_I(ctx[TVA_H_N]), oA = TVA_I(ctx[TVA_H_A]), op = TVA_I(ctx[TVA_H_PSI]), oy = TVA_I(ctx[TVA_H_YF]);
    long long i, j, c;
    tva_ensure_kinematics(ctx, q);
    for (c = 0; c < 6; c++) ctx[oA + c] = 0.0;
    for (i = 0; i < n; i++) {
        double awx, awy, awz, avx, avy, avz;
        tva_to_body(ctx, i, oA, oA);
        tva_add_joint(ctx, i, oA, x[i]);
        awx = ctx[oA], awy = ctx[oA + 1], awz = ctx[oA + 2], avx = ctx[oA + 3], avy = ctx[oA + 4], avz = ctx[oA + 5];
        for (j = 0; j < i + 1; j++) {
            const long long s = op + 6 * (n * i + j), orow = oy + 10 * (n * j + i);
            const double pwx = ctx[s], pwy = ctx[s + 1], pwz = ctx[s + 2], pvx = ctx[s + 3], pvy = ctx[s + 4], pvz = ctx[s + 5];
            ctx[orow] = (pvx * avx + pvy * avy) + pvz * avz;
            ctx[orow + 1] = (avy * pwz - avz * pwy) + (pvy * awz - pvz * awy);
            ctx[orow + 2] = (avz * pwx - avx * pwz) + (pvz * awx - pvx * awz);
            ctx[orow + 3] = (avx * pwy - avy * pwx) + (pvx * awy - pvy * awx);
            ctx[orow + 4] = pwx * awx;
            ctx[orow + 5] = pwx * awy + pwy * awx;
            ctx[orow + 6] = pwy * awy;
            ctx[orow + 7] = pwx * awz + pwz * awx;
            ctx[orow + 8] = pwy * awz + pwz * awy;
            ctx[orow + 9] = pwz * awz;
        }
    }
    tva_through_G(ctx, out);
}
