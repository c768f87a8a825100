"""Small discrete filters for controller signals (pure state, exact discretisation).

:class:`FilteredDerivative`: the rate of a sampled signal through the first-order filter
s / (tau s + 1), discretised by the matched pole, y_k = a y_(k-1) + (1 - a) (u_k - u_(k-1)) / T,
a = exp(-T / tau): a reference's rate for a feed-forward, an error's rate for a PD-type law,
without the noise a raw difference of a quantised signal carries.
"""

from __future__ import annotations

import math


class FilteredDerivative:
    """d u / dt through s / (tau s + 1): ``tau`` [s], sample period ``period`` [s]
    (tau = 0: the raw difference). The first sample gives 0."""

    __slots__ = ("_a", "_period", "_last", "value")

    def __init__(self, tau: float, period: float):
        self._a = math.exp(-period / tau) if tau > 0.0 else 0.0
        self._period = period
        self._last = None
        self.value = 0.0

    def reset(self) -> None:
        self._last, self.value = None, 0.0

    def __call__(self, u: float) -> float:
        """The filtered rate [unit of u / s] after sample ``u``."""
        if self._last is not None:
            raw = (u - self._last) / self._period
            self.value = self._a * self.value + (1.0 - self._a) * raw
        self._last = u
        return self.value
