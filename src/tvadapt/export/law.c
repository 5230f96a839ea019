/* tvadapt's law in C: a transcription of tvadapt.equations (law.py, projection.py, taylor.py) and of the step of
 * tvadapt.engine._kernel (control_step_into, realtime_step and what they call), statement by statement and in the
 * same order of floating-point operations, so that the compiled C gives the same bits as tvadapt's compiled step.
 * tests/test_export.py holds it to that: every controller on every built-in scenario, inside tvadapt's own
 * closed loop for the whole run (docs/export.md). A change to the Python law without the same change here fails
 * those tests.
 *
 * The functions here are static and read the design through `const tva_design *D` (the struct is generated from
 * tvadapt.engine._pack.DESIGN_FIELDS, the one field table); the model's regressors are tva_regressor and
 * tva_inertia_regressor, generated from the model's own Python source (tvadapt.export._c_model), or, for a robot
 * described as data, recursive.c.
 * Only <math.h>; no globals, no heap, no I/O. */

/* TVA_PROJECT_WORK_ROWS, TVA_MAX_SENT, TVA_PREDICT_WORK_ROWS, TVA_NEWTON_ITERS, TVA_MU_ITERS, TVA_SHRINK_ITERS, the
 * reset codes TVA_RECENTRE ... and TVA_DESIRED, TVA_MODEL, and TVA_TORQUE_BOUND (a step commanding more, or a
 * non-finite torque or estimate, is refused) are generated before this file from tvadapt's own constants
 * (tvadapt.engine._layout, _pack.Reset and Prediction, equations._projection, engine._kernel.TORQUE_BOUND), as is the
 * work struct tva_work (engine._layout.CONTROL_WORK and the state's sent) */

static double tva_maxd(double a, double b) { return b > a ? b : a; }

static double tva_mind(double a, double b) { return b < a ? b : a; }

static double tva_sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : (x == 0.0 ? 0.0 : x)); }

/* ---------------------------------------------------------------------------------------------------------------
 * equations/_taylor.py
 * --------------------------------------------------------------------------------------------------------------- */

static void tva_basis(double tau, long long p, double *out) {
    double v = 1.0;
    long long i;
    for (i = 0; i < p; i++) {
        out[i] = v;
        v *= tau;
    }
}

static void tva_basis_integral(double tau_a, double tau_b, long long p, double *out) {
    double pa = tau_a, pb = tau_b;
    long long i;
    for (i = 0; i < p; i++) {
        out[i] = (pb - pa) / (double)(i + 1);
        pa *= tau_a;
        pb *= tau_b;
    }
}

static void tva_taylor_shift(const double *c, long long p, double dt, double *out) {
    long long i, j;
    for (i = 0; i < p; i++) out[i] = 0.0;
    for (i = 0; i < p; i++) {
        double w = 1.0; /* C(j, i) dt^(j - i), starting at j = i */
        for (j = i; j < p; j++) {
            out[i] += w * c[j];
            w *= dt * (double)(j + 1) / (double)(j + 1 - i);
        }
    }
}

/* ---------------------------------------------------------------------------------------------------------------
 * equations/_projection.py: the smooth projection (13)-(14) and the metric projection onto {P <= 1}
 * --------------------------------------------------------------------------------------------------------------- */

static double tva_qpower(double x, double q) {
    if (1.0 <= q && q <= 64.0 && q == floor(q)) {
        long long k = (long long)q;
        double r = 1.0, b = x;
        for (;;) {
            if (k & 1) r *= b;
            k >>= 1;
            if (k == 0) return r;
            b *= b;
        }
    }
    return pow(x, q);
}

/* P(theta) of (13) for one group of m */
static double tva_projection_function(const double *th, const double *ce, const double *hw, double eps, double q, long long m) {
    double umax = 0.0, s = 0.0;
    long long j;
    for (j = 0; j < m; j++) umax = tva_maxd(umax, fabs((th[j] - ce[j]) / hw[j]));
    if (umax == 0.0) return (2.0 / eps) * (eps - 1.0);
    if (umax > 1.0 && q * log(umax) > 700.0) return HUGE_VAL;
    if (m == 1) return (2.0 / eps) * (tva_qpower(umax, q) * 1.0 - 1.0 + eps);
    for (j = 0; j < m; j++) s += tva_qpower(fabs((th[j] - ce[j]) / hw[j]) / umax, q);
    return (2.0 / eps) * (tva_qpower(umax, q) * s - 1.0 + eps);
}

/* Proj(theta, y) of (14) into out, work: m */
static void tva_smooth_projection(const double *th, const double *y, const double *ga, const double *ce, const double *hw,
                                  double eps, double q, long long m, double *out, double *work) {
    double P, u0, gy = 0.0, gGg = 0.0, a;
    double *g = work;
    long long j;
    for (j = 0; j < m; j++) out[j] = y[j];
    P = tva_projection_function(th, ce, hw, eps, q, m);
    if (!(P > 0.0)) return;
    u0 = (th[0] - ce[0]) / hw[0];
    if (m == 1 && isfinite(u0)) {
        g[0] = copysign(1.0, u0) / hw[0];
    } else {
        double umax = 0.0;
        for (j = 0; j < m; j++) umax = tva_maxd(umax, fabs((th[j] - ce[j]) / hw[j]));
        for (j = 0; j < m; j++) {
            double u = (th[j] - ce[j]) / hw[j];
            g[j] = copysign(tva_qpower(fabs(u) / umax, q - 1.0), u) / hw[j];
        }
    }
    for (j = 0; j < m; j++) {
        gy += g[j] * y[j];
        gGg += g[j] * ga[j] * g[j];
    }
    if (!(gy > 0.0 && gGg > 0.0)) return;
    a = tva_mind(P, 1.0) * gy / gGg;
    for (j = 0; j < m; j++) out[j] = y[j] - a * ga[j] * g[j];
}

static double tva_solve_scalar(double b, double lam, double q, double upper, double ntol) {
    double hi, lo, v;
    int it;
    if (b <= 0.0) return 0.0;
    if (lam <= 0.0) return b;
    hi = tva_mind(upper, b);
    if (hi > 1.0) {
        if (log(lam) + (q - 1.0) * log(hi) > log(2.0 * b)) hi = tva_mind(hi, exp((log(b) - log(lam)) / (q - 1.0)));
    } else if (lam * tva_qpower(hi, q - 1.0) > 2.0 * b) {
        hi = tva_mind(hi, pow(b / lam, 1.0 / (q - 1.0)));
    }
    lo = 0.0;
    v = hi;
    for (it = 0; it < TVA_NEWTON_ITERS; it++) {
        double p = tva_qpower(v, q - 2.0);
        double g = v + lam * (p * v) - b, vn;
        if (g == 0.0) return v;
        if (g > 0.0) hi = v;
        else lo = v;
        vn = v - g / (1.0 + lam * (q - 1.0) * p);
        if (fabs(vn - v) <= ntol * v) return vn;
        if (!(lo < vn && vn < hi)) vn = 0.5 * (lo + hi);
        if (hi - lo <= 1e-16 * hi) return vn;
        v = vn;
    }
    return v;
}

/* the KKT radii at mu into v (each solve started from upper); returns s = sum v^q, and -mu ds/dmu into *ms */
static double tva_sum_at(double mu, const double *w, const double *a, double q, long long m, const double *upper, double *v,
                         double ntol, double *ms_out) {
    double s = 0.0, ms = 0.0;
    long long j;
    for (j = 0; j < m; j++) {
        double b = fabs(w[j]), vj, vq, d;
        vj = tva_solve_scalar(b, mu * q / (2.0 * a[j]), q, upper[j], ntol);
        v[j] = vj;
        vq = tva_qpower(vj, q);
        s += vq;
        d = b - vj;
        if (d > 0.0) ms += q * vq * d / (vj + (q - 1.0) * d);
    }
    *ms_out = ms;
    return s;
}

/* a multiplier at which the KKT radii are feasible (_feasible_multiplier); B, K: work space of m */
static double tva_feasible_multiplier(const double *w, const double *a, double q, double r, long long m, double *B, double *K) {
    double pc = q / (q - 1.0), big = 0.0, acc = 0.0, N;
    long long j;
    int it;
    for (j = 0; j < m; j++) big = tva_maxd(big, a[j] * fabs(w[j]));
    for (j = 0; j < m; j++) {
        K[j] = pow(a[j] * fabs(w[j]) / big, pc);
        B[j] = tva_qpower(tva_mind(fabs(w[j]), 1.0), q);
        acc += K[j];
    }
    N = r / acc;
    for (it = 0; it < m + 1; it++) {
        double f = -r, slope = 0.0, Nn;
        for (j = 0; j < m; j++) {
            double x = K[j] * N;
            if (x >= B[j]) f += B[j];
            else {
                f += x;
                slope += K[j];
            }
        }
        if (!(f < 0.0 && slope > 0.0)) break;
        Nn = N - f / slope;
        if (!(Nn > N)) break;
        N = Nn;
    }
    return (2.0 / q) * big * pow(N, -1.0 / pc);
}

/* the KKT radii v_hi of the metric projection (_kkt_radii); v, v_lo: work space of m */
static void tva_kkt_radii(const double *w, const double *a, double q, double r, long long m, double *v, double *v_hi,
                          double *v_lo) {
    double ntol = sqrt(ldexp(1.0, -53) / (q - 1.0)), delta = (q + 4.0) * ldexp(1.0, -52), Lr = log(r), umax = 0.0;
    double mu_lo, mu_hi, mu, mu_f;
    long long j;
    int it;
    for (j = 0; j < m; j++) {
        umax = tva_maxd(umax, fabs(w[j]));
        v_lo[j] = fabs(w[j]);
    }
    if (!(umax < HUGE_VAL)) {
        for (j = 0; j < m; j++) v_hi[j] = HUGE_VAL;
        return;
    }
    mu_lo = 0.0;
    mu_hi = HUGE_VAL;
    mu = -1.0;
    if (umax <= 2.0 && q <= 64.0) {
        double s0 = 0.0, d0 = 0.0;
        for (j = 0; j < m; j++) {
            double b = fabs(w[j]), p1 = tva_qpower(b, q - 1.0);
            s0 += p1 * b;
            d0 += (q * q / (2.0 * a[j])) * p1 * p1;
        }
        if (s0 < 2.0 * r && d0 > 0.0) mu = (log(s0) - Lr) * s0 / d0 * (1.0 + 1e-3);
    }
    if (!(0.0 < mu && mu < HUGE_VAL)) mu = tva_feasible_multiplier(w, a, q, r, m, v, v_hi);
    mu_f = -1.0;
    for (it = 0; it < TVA_MU_ITERS; it++) {
        double ms, s, F, dF, x, mun;
        s = tva_sum_at(mu, w, a, q, m, v_lo, v, ntol, &ms);
        F = s > 0.0 ? log(s) - Lr : -HUGE_VAL;
        if (s > r) {
            mu_lo = mu;
            for (j = 0; j < m; j++) v_lo[j] = v[j];
        } else {
            mu_hi = mu;
            for (j = 0; j < m; j++) v_hi[j] = v[j];
            if (F >= -delta) return;
        }
        if (mu_hi < HUGE_VAL && mu_hi - mu_lo <= 1e-15 * mu_hi) return;
        dF = s > 0.0 ? -ms / s : 0.0;
        x = dF < 0.0 ? -(F + 0.5 * delta) / dF : 0.0;
        mun = x == x ? mu * exp(tva_maxd(-50.0, tva_mind(50.0, x))) : mu;
        if (!(mu_lo < mun && mun < mu_hi)) {
            if (mu_hi == HUGE_VAL) {
                if (mu_f < 0.0) mu_f = tva_feasible_multiplier(w, a, q, r, m, v, v_hi);
                mun = tva_maxd(mu_f, 2.0 * mu_lo);
                if (!(mun < HUGE_VAL)) break;
            } else if (mu_lo > 0.0) {
                mun = sqrt(mu_lo) * sqrt(mu_hi);
                if (!(mu_lo < mun && mun < mu_hi)) {
                    mun = 0.5 * (mu_lo + mu_hi);
                    if (!(mu_lo < mun && mun < mu_hi)) return;
                }
            } else {
                mun = 0.1 * mu_hi;
            }
        }
        mu = mun;
    }
    if (mu_hi == HUGE_VAL) {
        for (j = 0; j < m; j++) v_hi[j] = HUGE_VAL;
    }
}

/* metric projection of z (outside {P <= 1}) into out; W: 4 rows of stride ws */
static void tva_metric_projection_outside(const double *z, const double *ga, const double *ce, const double *hw, double eps,
                                          double q, long long m, double *out, double *W, long long ws) {
    double r, scale;
    double *w = W, *a = W + ws, *v_hi = W + 3 * ws;
    long long j, i;
    int k;
    for (j = 0; j < m; j++) {
        if (!isfinite(z[j])) {
            for (i = 0; i < m; i++) out[i] = z[i];
            return;
        }
    }
    r = 1.0 - 0.5 * eps;
    for (j = 0; j < m; j++) {
        w[j] = (z[j] - ce[j]) / hw[j];
        a[j] = hw[j] * hw[j] / ga[j];
    }
    if (m == 1) v_hi[0] = pow(r, 1.0 / q);
    else tva_kkt_radii(w, a, q, r, m, W + 2 * ws, v_hi, out); /* out: work space until the result is written */
    for (j = 0; j < m; j++) {
        if (!isfinite(v_hi[j])) {
            for (i = 0; i < m; i++) out[i] = ce[i];
            return;
        }
    }
    scale = 1.0;
    for (k = 0; k < TVA_SHRINK_ITERS; k++) {
        for (j = 0; j < m; j++) out[j] = ce[j] + hw[j] * copysign(scale * v_hi[j], w[j]);
        if (tva_projection_function(out, ce, hw, eps, q, m) <= 1.0) return;
        scale *= 1.0 - ldexp(1.0, k - 52);
    }
    for (j = 0; j < m; j++) out[j] = ce[j];
}

static void tva_metric_projection(const double *z, const double *ga, const double *ce, const double *hw, double eps, double q,
                                  long long m, double *out, double *W, long long ws) {
    long long j;
    if (tva_projection_function(z, ce, hw, eps, q, m) <= 1.0) {
        for (j = 0; j < m; j++) out[j] = z[j];
        return;
    }
    tva_metric_projection_outside(z, ga, ce, hw, eps, q, m, out, W, ws);
}

static int tva_contiguous(const long long *group, long long N) {
    long long j;
    for (j = 1; j < N; j++)
        if (group[j] < group[j - 1]) return 0;
    return 1;
}

static long long tva_gather(const long long *group, long long N, long long g, const double *src, double *dst) {
    long long j, k = 0;
    for (j = 0; j < N; j++)
        if (group[j] == g) dst[k++] = src[j];
    return k;
}

static void tva_scatter(const long long *group, long long N, long long g, const double *src, double *dst) {
    long long j, k = 0;
    for (j = 0; j < N; j++)
        if (group[j] == g) dst[j] = src[k++];
}

/* one projected estimator step, group by group (project_step_into); W: TVA_PROJECT_WORK_ROWS rows of stride N */
static void tva_project_step(const tva_design *D, const double *theta, const double *step, double *out, double *W) {
    const long long N = D->theta0_n;
    const double *ga = D->gamma_safe, *ce = D->centre, *hw = D->half_width;
    long long j, g, i;
    for (j = 0; j < N; j++) out[j] = theta[j];
    if (tva_contiguous(D->group, N)) {
        long long a = 0;
        for (g = 0; g < D->n_groups; g++) {
            long long b = a, m;
            double *d = W + 5 * N, *z = W + 6 * N, *work = W + 7 * N;
            while (b < N && D->group[b] == g) b++;
            m = b - a;
            if (m == 0) continue;
            tva_smooth_projection(theta + a, step + a, ga + a, ce + a, hw + a, D->eps[g], D->q_exp[g], m, d, work);
            for (i = 0; i < m; i++) z[i] = theta[a + i] + d[i];
            tva_metric_projection(z, ga + a, ce + a, hw + a, D->eps[g], D->q_exp[g], m, out + a, W + 8 * N, N);
            a = b;
        }
        return;
    }
    for (g = 0; g < D->n_groups; g++) {
        double *th = W, *st = W + N, *gg = W + 2 * N, *cc = W + 3 * N, *hh = W + 4 * N, *d = W + 5 * N, *z = W + 6 * N,
               *nw = W + 7 * N;
        long long m = tva_gather(D->group, N, g, theta, th);
        if (m == 0) continue;
        tva_gather(D->group, N, g, step, st);
        tva_gather(D->group, N, g, ga, gg);
        tva_gather(D->group, N, g, ce, cc);
        tva_gather(D->group, N, g, hw, hh);
        tva_smooth_projection(th, st, gg, cc, hh, D->eps[g], D->q_exp[g], m, d, nw);
        for (i = 0; i < m; i++) z[i] = th[i] + d[i];
        tva_metric_projection(z, gg, cc, hh, D->eps[g], D->q_exp[g], m, nw, W + 8 * N, N);
        tva_scatter(D->group, N, g, nw, out);
    }
}

/* step (b) alone: each group projected onto {P <= 1} (clip_to_set_into); W as tva_project_step's */
static void tva_clip_to_set(const tva_design *D, const double *theta, double *out, double *W) {
    const long long N = D->theta0_n;
    const double *ga = D->gamma_safe, *ce = D->centre, *hw = D->half_width;
    long long j, g;
    for (j = 0; j < N; j++) out[j] = theta[j];
    if (tva_contiguous(D->group, N)) {
        long long a = 0;
        for (g = 0; g < D->n_groups; g++) {
            long long b = a;
            while (b < N && D->group[b] == g) b++;
            if (b > a) tva_metric_projection(theta + a, ga + a, ce + a, hw + a, D->eps[g], D->q_exp[g], b - a, out + a, W + 8 * N, N);
            a = b;
        }
        return;
    }
    for (g = 0; g < D->n_groups; g++) {
        double *th = W, *gg = W + 2 * N, *cc = W + 3 * N, *hh = W + 4 * N, *nw = W + 7 * N;
        long long m = tva_gather(D->group, N, g, theta, th);
        if (m == 0) continue;
        tva_gather(D->group, N, g, ga, gg);
        tva_gather(D->group, N, g, ce, cc);
        tva_gather(D->group, N, g, hw, hh);
        tva_metric_projection(th, gg, cc, hh, D->eps[g], D->q_exp[g], m, nw, W + 8 * N, N);
        tva_scatter(D->group, N, g, nw, out);
    }
}

/* ---------------------------------------------------------------------------------------------------------------
 * equations/_law.py: law (10) and the exact-ZOH update (15)-(17)
 * --------------------------------------------------------------------------------------------------------------- */

/* Phi (nc x N, row-major) for the power weights w */
static void tva_design_regressor(const tva_design *D, long long nc, long long m, const double *Y1, const double *Y2,
                                 const double *Yf, const double *w, double *Phi) {
    const long long N = D->theta0_n;
    long long a, e, col = 0;
    for (a = 0; a < nc * N; a++) Phi[a] = 0.0;
    for (e = 0; e < D->coef_param_n; e++) {
        long long j = D->coef_param[e], i = D->coef_order[e];
        for (a = 0; a < nc; a++) {
            double v = w[i] * Y1[a * m + j];
            if (i >= 1) v += 0.5 * (double)i * w[i - 1] * Y2[a * m + j];
            Phi[a * N + col] = v;
        }
        col++;
    }
    for (e = 0; e < D->fric_col_n; e++) {
        long long c = D->fric_col[e];
        for (a = 0; a < nc; a++) Phi[a * N + col] = w[0] * Yf[a * 2 * nc + c];
        col++;
    }
    for (e = 0; e < D->dist_joint_n; e++) {
        Phi[D->dist_joint[e] * N + col] = -w[D->dist_order[e]];
        col++;
    }
}

/* ---------------------------------------------------------------------------------------------------------------
 * engine/_kernel.py: one sample of the controller
 * --------------------------------------------------------------------------------------------------------------- */

static double tva_factorial(long long p) {
    double f = 1.0;
    long long i;
    for (i = 2; i < p + 1; i++) f *= (double)i;
    return f;
}

static double tva_power(double x, long long i) {
    double p = 1.0;
    long long k;
    for (k = 0; k < i; k++) p *= x;
    return p;
}

static double tva_binomial(long long k, long long j) {
    double c = 1.0;
    long long i;
    for (i = 0; i < j; i++) c = c * (double)(k - i) / (double)(i + 1);
    return c;
}

static void tva_smooth_polynomial(const tva_design *D, const long long *owner, const long long *order, long long n_owner,
                                  long long offset, long long which, long long p, const double *old, double *nw) {
    double d_old = 0.0, A = 0.0, B = 0.0, top = 0.0, lam;
    long long e, e_top = -1;
    for (e = 0; e < n_owner; e++) {
        if (owner[e] == which) {
            long long i = order[e];
            double ce = D->centre[offset + e], ga = D->gamma_safe[offset + e];
            d_old += (old[i] - ce) * (old[i] - ce) / ga;
            if (i < p - 1) {
                A += (nw[i] - ce) * (nw[i] - ce) / ga;
            } else {
                B = (old[i] - ce) * (old[i] - ce) / ga;
                top = ce;
                e_top = e;
            }
        }
    }
    if (e_top < 0 || B <= 0.0) return;
    if (A + B > d_old) {
        lam = d_old > A ? sqrt((d_old - A) / B) : 0.0;
        nw[p - 1] = top + lam * (old[p - 1] - top);
    }
}

/* the estimates at an interval boundary into out; W: TVA_PROJECT_WORK_ROWS + 3 rows of stride N */
static void tva_interval_reset(const tva_design *D, const double *theta, double *out, double *W) {
    const long long N = D->theta0_n, ncoef = D->coef_param_n, base = D->coef_param_n + D->fric_col_n;
    double *tmp = W + TVA_PROJECT_WORK_ROWS * N, *c = W + (TVA_PROJECT_WORK_ROWS + 1) * N, *sh = W + (TVA_PROJECT_WORK_ROWS + 2) * N;
    long long k, e, j, a, r;
    if (D->reset == TVA_HOLD) {
        for (k = 0; k < N; k++) out[k] = theta[k];
        return;
    }
    if (D->reset == TVA_RESTART) {
        for (k = 0; k < N; k++) out[k] = theta[k];
        for (e = 0; e < ncoef; e++) out[e] = D->centre[e];
        for (e = base; e < N; e++) out[e] = D->centre[e];
        return;
    }
    for (k = 0; k < N; k++) tmp[k] = theta[k];
    for (j = 0; j < D->order_phi_n; j++) {
        long long p = D->order_phi[j];
        if (p > 1) {
            for (e = 0; e < ncoef; e++)
                if (D->coef_param[e] == j) c[D->coef_order[e]] = tmp[e];
            tva_taylor_shift(c, p, D->interval, sh);
            if (D->reset == TVA_SMOOTH) tva_smooth_polynomial(D, D->coef_param, D->coef_order, ncoef, 0, j, p, c, sh);
            for (e = 0; e < ncoef; e++)
                if (D->coef_param[e] == j) tmp[e] = sh[D->coef_order[e]];
        }
    }
    r = D->order_d;
    if (r > 1) {
        for (a = 0; a < D->joints_n; a++) {
            for (e = 0; e < D->dist_joint_n; e++)
                if (D->dist_joint[e] == a) c[D->dist_order[e]] = tmp[base + e];
            tva_taylor_shift(c, r, D->interval, sh);
            if (D->reset == TVA_SMOOTH) tva_smooth_polynomial(D, D->dist_joint, D->dist_order, D->dist_joint_n, base, a, r, c, sh);
            for (e = 0; e < D->dist_joint_n; e++)
                if (D->dist_joint[e] == a) tmp[base + e] = sh[D->dist_order[e]];
        }
    }
    tva_clip_to_set(D, tmp, out, W);
}

/* the drift of a continuously re-expanded disturbance polynomial over one sample (B3), added to delta */
static void tva_reexpansion_drift(const tva_design *D, const double *theta, double *delta) {
    const long long base = D->coef_param_n + D->fric_col_n, nd = D->dist_joint_n;
    long long e, f;
    for (e = 0; e < nd; e++) {
        long long a = D->dist_joint[e], j = D->dist_order[e];
        double v = 0.0;
        for (f = 0; f < nd; f++) {
            long long k = D->dist_order[f];
            if (D->dist_joint[f] == a && k > j) {
                double c = tva_binomial(k, j) * tva_power(D->Ts, k - j);
                v += c * theta[base + f] + (c / (double)(k - j + 1)) * delta[base + f];
            }
        }
        delta[base + e] += v;
    }
}

/* the work space of one step (the arrays of control_step_into) */
/* solve_spd_into: out = A^-1 b by Gaussian elimination without pivoting, in place on A (n x n, row-major) and b */
static void tva_solve_spd(long long n, double *A, double *b, double *out) {
    long long i, j, k;
    for (k = 0; k < n; k++) {
        for (i = k + 1; i < n; i++) {
            double f = A[i * n + k] / A[k * n + k];
            for (j = k; j < n; j++) A[i * n + j] = A[i * n + j] - f * A[k * n + j];
            b[i] = b[i] - f * b[k];
        }
    }
    for (i = n - 1; i >= 0; i--) {
        double v = b[i];
        for (j = i + 1; j < n; j++) v -= A[i * n + j] * out[j];
        out[i] = v / A[i * n + i];
    }
}

/* model_acceleration_into: the design model's acceleration under the held command u (L4) */
static void tva_model_acceleration(const tva_design *D, const tva_work *K, const double *theta, double tau_, const double *q,
                                   const double *dq, const double *u, double *phi, double *dphi, double *zero, double *dh,
                                   double *rhs, double *Mh, double *out) {
    const long long nc = D->joints_n, m = D->order_phi_n, ncoef = D->coef_param_n, nf = D->fric_col_n;
    const long long base = ncoef + nf;
    double *Y1 = K->Y1, *Y2 = K->Y2;
    long long a, b, c, e, j;
    for (j = 0; j < m; j++) {
        phi[j] = 0.0;
        dphi[j] = 0.0;
    }
    for (e = 0; e < ncoef; e++) {
        long long i = D->coef_order[e];
        phi[D->coef_param[e]] += theta[e] * tva_power(tau_, i);
        if (i > 0) dphi[D->coef_param[e]] += (double)i * theta[e] * tva_power(tau_, i - 1);
    }
    for (a = 0; a < nc; a++) {
        dh[a] = 0.0;
        zero[a] = 0.0;
    }
    for (e = 0; e < D->dist_joint_n; e++) dh[D->dist_joint[e]] += theta[base + e] * tva_power(tau_, D->dist_order[e]);
    tva_regressor(K->ctx, q, dq, dq, zero, Y1);
    tva_inertia_regressor(K->ctx, q, dq, Y2);
    for (a = 0; a < nc; a++) {
        double v = u[a] + dh[a];
        for (j = 0; j < m; j++) v -= Y1[a * m + j] * phi[j] + Y2[a * m + j] * dphi[j];
        rhs[a] = v;
    }
    for (c = 0; c < nf; c++) { /* the friction regressor's columns, sgn(dq) */
        long long col = D->fric_col[c];
        if (col < nc)
            rhs[col] -= theta[ncoef + c] * dq[col];
        else
            rhs[col - nc] -= theta[ncoef + c] * tva_sign(dq[col - nc]);
    }
    for (b = 0; b < nc; b++) {
        zero[b] = 1.0;
        tva_inertia_regressor(K->ctx, q, zero, Y2);
        zero[b] = 0.0;
        for (a = 0; a < nc; a++) {
            double v = 0.0;
            for (j = 0; j < m; j++) v += Y2[a * m + j] * phi[j];
            Mh[a * nc + b] = v;
        }
    }
    tva_solve_spd(nc, Mh, rhs, out);
}

/* model_prediction_into: the state at t + lookahead Ts through the design model (L4), in place on q, dq: RK4 per sample
 * (L6), its four stages one loop */
static void tva_model_prediction(const tva_design *D, const tva_work *K, const double *theta, double tau0, double *q, double *dq) {
    const long long nc = D->joints_n, m = D->order_phi_n;
    const double Ts = D->Ts;
    double *PR = K->PR;
    double *q1 = PR, *V = PR + nc, *Acc = PR + 5 * nc, *zero = PR + 9 * nc, *dh = PR + 10 * nc, *rhs = PR + 11 * nc;
    double *phi = PR + TVA_PREDICT_WORK_ROWS * nc, *dphi = phi + m, *Mh = phi + 2 * m;
    long long a, j, st;
    for (j = 0; j < D->lookahead; j++) {
        const double *u = K->sent + j * nc;
        double tj = tau0 + (double)j * Ts;
        for (a = 0; a < nc; a++) {
            q1[a] = q[a];
            V[a] = dq[a];
        }
        for (st = 0; st < 4; st++) { /* the stages at tj + (0, 1/2, 1/2, 1) Ts */
            double node = st == 0 ? 0.0 : (st == 3 ? 1.0 : 0.5);
            tva_model_acceleration(D, K, theta, tj + node * Ts, q1, V + st * nc, u, phi, dphi, zero, dh, rhs, Mh, Acc + st * nc);
            if (st < 3) {
                double hs = (st == 2 ? 1.0 : 0.5) * Ts;
                for (a = 0; a < nc; a++) {
                    q1[a] = q[a] + hs * V[st * nc + a];
                    V[(st + 1) * nc + a] = dq[a] + hs * Acc[st * nc + a];
                }
            }
        }
        for (a = 0; a < nc; a++) {
            q[a] = q[a] + (Ts / 6.0) * (V[a] + 2.0 * V[nc + a] + 2.0 * V[2 * nc + a] + V[3 * nc + a]);
            dq[a] = dq[a] + (Ts / 6.0) * (Acc[a] + 2.0 * Acc[nc + a] + 2.0 * Acc[2 * nc + a] + Acc[3 * nc + a]);
        }
    }
}

/* control_step_into: law (10) and the update (15)-(17) for one sample; returns the new count (theta_out, *t0 set), or -1
 * when the step is refused (a torque not finite or beyond TVA_TORQUE_BOUND, an estimate not finite): then tau_out, s_out,
 * robust_out and the commands in flight are not written */
static long long tva_control_step(const tva_design *D, const tva_work *K, double *theta_out, const double *theta, long long count,
                                  double *t0, const double *qd, const double *dqd, const double *ddqd, const double *q_full,
                                  const double *dq_full, double *tau_out, double *s_out, double *robust_out) {
    const long long nc = D->joints_n, N = D->theta0_n, m = D->order_phi_n;
    double *q = K->q, *dq = K->dq, *s = K->s, *dqr = K->dqr, *ddqr = K->ddqr, *Y1 = K->Y1, *Y2 = K->Y2, *Yf = K->Yf;
    const double *dphi = D->dphi, *ddphi = D->ddphi, *dd = D->dd, *nw = theta;
    double tau_;
    long long a, c, i, j;
    for (a = 0; a < nc; a++) {
        q[a] = q_full[D->joints[a]];
        dq[a] = dq_full[D->joints[a]];
    }
    if (D->lookahead > 0 && D->prediction == TVA_MODEL) { /* the commands in flight through the design model (L4) */
        tva_model_prediction(D, K, theta, D->reexpand ? 0.0 : (double)count * D->Ts, q, dq);
    } else if (D->lookahead > 0) { /* the delay-aware law (L1) */
        double h = (double)D->lookahead * D->Ts;
        for (a = 0; a < nc; a++) {
            q[a] = q[a] + h * dq[a] + (0.5 * h * h) * ddqd[a];
            dq[a] = dq[a] + h * ddqd[a];
        }
    }
    for (a = 0; a < nc; a++) { /* tracking errors (Section 4) */
        K->e[a] = q[a] - qd[a];
        K->de[a] = dq[a] - dqd[a];
        s[a] = K->de[a] + D->lam[a] * K->e[a];
        dqr[a] = dqd[a] - D->lam[a] * K->e[a];
        ddqr[a] = ddqd[a] - D->lam[a] * K->de[a];
    }
    tau_ = (D->reexpand ? 0.0 : (double)count * D->Ts) + (double)D->lookahead * D->Ts;
    if (D->feedforward) {
        tva_regressor(K->ctx, qd, dqd, dqd, ddqd, Y1);
        for (i = 0; i < nc * m; i++) Y2[i] = 0.0;
        for (i = 0; i < 2 * nc * nc; i++) Yf[i] = 0.0;
        for (j = 0; j < nc; j++) {
            Yf[j * 2 * nc + j] = dqd[j];
            Yf[j * 2 * nc + nc + j] = tva_sign(dqd[j]);
        }
    } else {
        const double *dsign = D->friction_sign_dqr ? dqr : dq;
        tva_regressor(K->ctx, q, dq, dqr, ddqr, Y1);
        for (a = 0; a < nc; a++) K->x[a] = dq[a] + dqr[a];
        tva_inertia_regressor(K->ctx, q, K->x, Y2);
        for (i = 0; i < 2 * nc * nc; i++) Yf[i] = 0.0;
        for (j = 0; j < nc; j++) {
            Yf[j * 2 * nc + j] = dq[j];
            Yf[j * 2 * nc + nc + j] = tva_sign(dsign[j]);
        }
    }
    if (D->residue_elapsed) { /* residue bounds (5), (7), (9) at the end of the held sample */
        double tt = tau_ + D->Ts, scale;
        long long r = D->order_d;
        for (j = 0; j < m; j++) {
            long long p = D->order_phi[j];
            K->r_dphi[j] = D->c_phi[j] * pow(tt, (double)p) / tva_factorial(p);
            K->r_ddphi[j] = D->c_phi[j] * pow(tt, (double)(p - 1)) / tva_factorial(p - 1);
        }
        scale = r > 0 ? pow(tt, (double)r) / tva_factorial(r) : 1.0;
        for (a = 0; a < D->c_d_n; a++) K->r_dd[a] = D->c_d[a] * scale;
        dphi = K->r_dphi;
        ddphi = K->r_ddphi;
        dd = K->r_dd;
    }
    /* law (10): u = -Kv s + Phi(w) theta - rho sgn(s) */
    tva_basis(tau_, D->pmax, K->wb);
    tva_design_regressor(D, nc, m, Y1, Y2, Yf, K->wb, K->Phi);
    for (a = 0; a < nc; a++) { /* robust gain rho_a */
        double r = dd[a];
        for (j = 0; j < m; j++) r += fabs(Y1[a * m + j]) * dphi[j] + 0.5 * fabs(Y2[a * m + j]) * ddphi[j];
        K->robust[a] = r;
    }
    for (a = 0; a < nc; a++) { /* switching */
        if (D->boundary_layer > 0.0) {
            double v = s[a] / D->boundary_layer;
            K->sw[a] = v > 1.0 ? 1.0 : (v < -1.0 ? -1.0 : v);
        } else {
            K->sw[a] = s[a] > 0.0 ? 1.0 : (s[a] < 0.0 ? -1.0 : 0.0);
        }
    }
    for (a = 0; a < nc; a++) {
        double v;
        K->robust[a] *= K->sw[a];
        v = -D->Kv[a] * s[a] - K->robust[a];
        for (c = 0; c < N; c++) v += K->Phi[a * N + c] * theta[c];
        K->u[a] = v;
    }
    if (D->adapts) { /* (15)-(17) over the sample, then the projection (12)-(14) */
        if (D->reexpand) {
            for (i = 0; i < D->pmax; i++) K->wi[i] = D->Ts;
        } else {
            tva_basis_integral(tau_, tau_ + D->Ts, D->pmax, K->wi);
        }
        tva_design_regressor(D, nc, m, Y1, Y2, Yf, K->wi, K->Phi);
        for (c = 0; c < N; c++) {
            double v = 0.0;
            for (a = 0; a < nc; a++) v += K->Phi[a * N + c] * s[a];
            K->delta[c] = -D->gamma[c] * v;
        }
        if (D->reexpand) tva_reexpansion_drift(D, theta, K->delta);
        tva_project_step(D, theta, K->delta, K->stepped, K->PW);
        nw = K->stepped;
    }
    count = count + 1;
    if (D->interval_samples > 0 && count >= D->interval_samples) {
        tva_interval_reset(D, nw, theta_out, K->RW);
        count = 0;
        *t0 = *t0 + D->interval;
    } else {
        for (c = 0; c < N; c++) theta_out[c] = nw[c];
    }
    { /* the step's result, checked before anything is written (docs/reliability.md) */
        int ok = 1;
        for (a = 0; a < nc; a++) ok = ok && fabs(K->u[a]) <= TVA_TORQUE_BOUND; /* false for a NaN too */
        for (c = 0; c < N; c++) ok = ok && isfinite(theta_out[c]);
        if (!ok) return -1;
    }
    for (a = 0; a < D->open_loop_n; a++) tau_out[a] = D->open_loop[a];
    for (a = 0; a < nc; a++) {
        tau_out[D->joints[a]] = K->u[a];
        s_out[a] = s[a];
        robust_out[a] = K->robust[a];
    }
    if (D->lookahead > 0 && D->prediction == TVA_MODEL) { /* the commands in flight, oldest first */
        for (j = 0; j < D->lookahead - 1; j++)
            for (a = 0; a < nc; a++) K->sent[j * nc + a] = K->sent[(j + 1) * nc + a];
        for (a = 0; a < nc; a++) K->sent[(D->lookahead - 1) * nc + a] = K->u[a];
    }
    return count;
}
