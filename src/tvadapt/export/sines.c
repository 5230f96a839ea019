/* the desired trajectory's sines (engine/_kernel.py sine_values), for <prefix>_step */
/* SineBank components at one time (sine_values) */
static void tva_sine_values(const tva_design *D, double t, long long order, double *out) {
    const long long cols = D->des_A_cols;
    const double shift = (double)order * 3.141592653589793 / 2.0;
    long long a, j;
    for (a = 0; a < D->des_offset_n; a++) {
        double v = 0.0;
        for (j = 0; j < cols; j++)
            v += D->des_A[a * cols + j] * pow(D->des_w[a * cols + j], (double)order) *
                 sin(D->des_w[a * cols + j] * t + D->des_ph[a * cols + j] + shift);
        out[a] = order == 0 ? v + D->des_offset[a] : v;
    }
}
