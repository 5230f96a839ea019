/* used by the model's functions (tvadapt.export._c_model) */
/* x^k for a constant integer k of a model's source: exponentiation by squaring, numba's integer power */
static double tva_ipow(double x, long long k) {
    double r = 1.0, b = x;
    long long e = k < 0 ? -k : k;
    while (e != 0) {
        if (e & 1) r *= b;
        e >>= 1;
        b *= b;
    }
    return k < 0 ? 1.0 / r : r;
}

