"""Experiments built on many runs: the paper's reproduction and its claims, robustness and margins, the
separation study, the filling arm, the study of T, p, r, parameter sweeps and automatic tuning."""
