"""A vector of sum-of-sines signals, evaluated fast: ``f_a(t) = offset_a + sum_k A_ak sin(w_ak t + ph_ak)``.

Used for the plant's true parameters phi(t), its disturbance d(t) and the desired trajectory
q_d(t). Each component's exact derivative bound comes from :class:`tvadapt.taylor.Sines`.
"""

from __future__ import annotations

import math

import numpy as np

from .scenarios.schema import Signal
from .taylor import Sines


class SineBank:
    def __init__(self, signals: tuple[Signal, ...] | list[Signal]):
        self.signals = tuple(signals)
        k = max([len(s.amplitude) for s in self.signals] + [1])
        n = len(self.signals)
        self.offset = np.zeros(n)
        self.A = np.zeros((n, k))
        self.w = np.zeros((n, k))
        self.ph = np.zeros((n, k))
        for a, s in enumerate(self.signals):
            self.offset[a] = s.offset
            for j, amp in enumerate(s.amplitude):
                self.A[a, j] = amp
                self.w[a, j] = 2.0 * math.pi * s.frequency[j]
                self.ph[a, j] = s.phase[j] if s.phase else 0.0
        self.constant = not np.any(self.A * self.w)

    def __len__(self) -> int:
        return len(self.signals)

    def value(self, t: float) -> np.ndarray:
        if self.constant:
            return self.offset.copy()
        return self.offset + (self.A * np.sin(self.w * t + self.ph)).sum(axis=1)

    def derivative(self, t: float, order: int) -> np.ndarray:
        if order == 0:
            return self.value(t)
        if self.constant:
            return np.zeros_like(self.offset)
        return (self.A * self.w**order * np.sin(self.w * t + self.ph + order * math.pi / 2)).sum(axis=1)

    def values(self, t: np.ndarray, order: int = 0) -> np.ndarray:
        """All components at many times: shape (len(t), n)."""
        t = np.asarray(t, float)[:, None, None]
        v = (self.A * self.w**order * np.sin(self.w * t + self.ph + order * math.pi / 2)).sum(axis=2)
        return v + (self.offset if order == 0 else 0.0)

    def sines(self, a: int) -> Sines:
        s = self.signals[a]
        return Sines(offset=s.offset, amplitude=tuple(s.amplitude), frequency=tuple(s.frequency),
                     phase=tuple(s.phase) if s.phase else tuple(0.0 for _ in s.amplitude))

    def derivative_bound(self, order: int) -> np.ndarray:
        """sup_t |f_a^(order)| per component (exact for one sinusoid; see taylor.Sines)."""
        return np.array([self.sines(a).derivative_bound(order) for a in range(len(self))])
