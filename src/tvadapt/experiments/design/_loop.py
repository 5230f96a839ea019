"""The exact sampled linear s-loop with computation delay: what the gains rule's w0 is checked against.

Linearised about exact parameter estimates, joint a's sliding variable obeys ``I s' = u_applied + d``
(docs/method.md: law (10) with the estimates exact leaves ``-Kv s - d_hat``). In the sampled loop
the command ``u_n = -Kv s_n - sum_j l_j (tau_n + h)^j`` (h = lookahead Ts, (L2)) is computed at
sample n and applied, held, over sample ``n + delay``; the disturbance estimator's update is the
exact integral over the sample in which that command acts ((L3); without lookahead, over sample n):

    s_{n+1} = s_n + (Ts / I) u_{n - delay}
    l_j    += Gamma_j s_n int_{tau_n + h}^{tau_n + h + Ts} tau^j dtau                       (17), (L3)

and at each interval boundary the ``recentre`` Taylor shift. :func:`interval_map` is the linear map
of the state (s, l_0 .. l_{r-1}, the commands still in the delay line) over one interval, and its
spectral radius says whether the sampled loop is stable (< 1) and how fast it decays (the
per-interval factor). :mod:`tvadapt.experiments.study._gains` places the poles of the Ts -> 0 limit without
delay; this is the check the design adds on top (docs/design.md).
"""

from __future__ import annotations

from math import comb

import numpy as np


def interval_map(inertia: float, kv: float, gammas, N: int, Ts: float, delay: int = 0, lookahead: int = 0) -> np.ndarray:
    """The state map over one interval of N samples: state (s, l_0 .. l_{r-1}, u_{n-1} .. u_{n-delay})."""
    r = len(gammas)
    nx = 1 + r + delay
    h = lookahead * Ts
    M = np.eye(nx)
    for n in range(N):
        tn = n * Ts + h
        A = np.zeros((nx, nx))
        # the command computed now, as a row over the state
        u = np.zeros(nx)
        u[0] = -kv
        for j in range(r):
            u[1 + j] = -(tn ** j if j else 1.0)
        applied = u if delay == 0 else np.eye(nx)[1 + r + delay - 1]  # the oldest command in the line
        A[0] = np.eye(nx)[0] + (Ts / inertia) * applied
        for j in range(r):
            A[1 + j] = np.eye(nx)[1 + j]
            A[1 + j, 0] += gammas[j] * ((tn + Ts) ** (j + 1) - tn ** (j + 1)) / (j + 1)
        if delay:
            A[1 + r] = u  # the new command enters the line
            for k in range(1, delay):
                A[1 + r + k] = np.eye(nx)[1 + r + k - 1]
        M = A @ M
    S = np.eye(nx)
    for k in range(r):
        for j in range(k, r):
            S[1 + k, 1 + j] = comb(j, k) * (N * Ts) ** (j - k)
    return S @ M


def spectral_radius(inertia: float, kv: float, gammas, N: int, Ts: float, delay: int = 0, lookahead: int = 0) -> float:
    """The largest |eigenvalue| of :func:`interval_map`: < 1 is a stable sampled loop."""
    return float(np.abs(np.linalg.eigvals(interval_map(inertia, kv, gammas, N, Ts, delay, lookahead))).max())


def decay_rate(inertia: float, kv: float, gammas, N: int, Ts: float, delay: int = 0, lookahead: int = 0) -> float:
    """-ln(spectral radius) / T (1/s): the slowest mode's decay rate; <= 0 is unstable."""
    rho = spectral_radius(inertia, kv, gammas, N, Ts, delay, lookahead)
    return float(-np.log(max(rho, 1e-300)) / (N * Ts))
