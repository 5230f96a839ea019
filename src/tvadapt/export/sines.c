/* the desired trajectory's sines and ramps (engine/_kernel.py sine_values and smootherstep), for <prefix>_step */
static double tva_smootherstep(double x, long long order) {
    if (order == 0) return ((((6.0 * x + -15.0) * x + 10.0) * x + 0.0) * x + 0.0) * x + 0.0;
    if (order == 1) return (((30.0 * x + -60.0) * x + 30.0) * x + 0.0) * x + 0.0;
    return ((120.0 * x + -180.0) * x + 60.0) * x + 0.0;
}

/* SineBank components at one time (sine_values): the sines' sum, the offset, then the ramps' sum */
static void tva_sine_values(const tva_design *D, double t, long long order, double *out) {
    const long long cols = D->des_A_cols, rc = D->des_r_change_cols;
    const double shift = (double)order * 3.141592653589793 / 2.0;
    long long a, j;
    int ramps = 0;
    for (a = 0; a < D->des_r_change_rows * rc; a++) ramps = ramps || D->des_r_change[a] != 0.0;
    for (a = 0; a < D->des_offset_n; a++) {
        double v = 0.0;
        for (j = 0; j < cols; j++)
            v += D->des_A[a * cols + j] * pow(D->des_w[a * cols + j], (double)order) *
                 sin(D->des_w[a * cols + j] * t + D->des_ph[a * cols + j] + shift);
        v = order == 0 ? v + D->des_offset[a] : v;
        if (ramps) {
            double r = 0.0;
            for (j = 0; j < rc; j++) {
                const double c = D->des_r_change[a * rc + j], dur = D->des_r_dur[a * rc + j];
                double x;
                if (c == 0.0) continue;
                if (dur == 0.0) { /* a jump: its value from start on, no derivative */
                    if (order == 0 && t >= D->des_r_start[a * rc + j]) r += c;
                    continue;
                }
                x = (t - D->des_r_start[a * rc + j]) / dur;
                if (order == 0)
                    r += c * (x >= 1.0 ? 1.0 : (x > 0.0 ? tva_smootherstep(x, 0) : 0.0));
                else if (x > 0.0 && x < 1.0)
                    r += c * tva_smootherstep(x, order) / pow(dur, (double)order);
            }
            v = v + r;
        }
        out[a] = v;
    }
}
