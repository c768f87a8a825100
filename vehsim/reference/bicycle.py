"""Analytic transfer functions of the linear bicycle model (controllers.common.bicycle.BicycleModel).

The 2-DOF single-track model d[vy, r]/dt = A [vy, r] + B delta (``BicycleModel.state_matrices``)
has the yaw-rate response to the front road-wheel angle

    r / delta = (b1 s + b0) / (s^2 + a1 s + a0),   a1 = -tr(A), a0 = det(A),
    b1 = B_r, b0 = A_rv B_v - A_vv B_r,

i.e. G (1 + T s) / (s^2 / wn^2 + 2 zeta s / wn + 1) with wn^2 = det(A),
zeta = -tr(A) / (2 wn), steady gain G = b0 / a0 (equal to ``BicycleModel.yaw_rate_gain``) and
the zero's time constant T = b1 / b0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from controllers.common.bicycle import BicycleModel


@dataclass(frozen=True)
class YawTransfer:
    """Yaw rate / front road-wheel angle of a bicycle model at one speed."""

    speed: float                # vx [m/s]
    gain: float                 # steady-state r / delta [1/s]
    natural_frequency: float    # wn [rad/s]
    damping: float              # zeta [-]
    zero_time_constant: float   # T [s]

    @property
    def num(self) -> np.ndarray:
        return self.gain * self.natural_frequency**2 * np.array([self.zero_time_constant, 1.0])

    @property
    def den(self) -> np.ndarray:
        wn, z = self.natural_frequency, self.damping
        return np.array([1.0, 2.0 * z * wn, wn * wn])

    def step_response(self, t: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """Yaw rate [rad/s] for the road-wheel angle history ``delta`` [rad] on times ``t``."""
        _, y, _ = signal.lsim((self.num, self.den), delta, t)
        return y

    def frequency_response(self, f_hz) -> np.ndarray:
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        return np.polyval(self.num, s) / np.polyval(self.den, s)


def yaw_transfer(bike: BicycleModel, vx: float) -> YawTransfer:
    """The analytic yaw-rate transfer function of ``bike`` at speed ``vx`` [m/s]."""
    A, B = bike.state_matrices(vx)
    wn, zeta = bike.natural_frequency_damping(vx)
    a0 = float(np.linalg.det(A))
    b1 = float(B[1])
    b0 = float(A[1, 0] * B[0] - A[0, 0] * B[1])
    gain = b0 / a0
    assert math.isclose(gain, bike.yaw_rate_gain(vx), rel_tol=1e-9), (gain, bike.yaw_rate_gain(vx))
    return YawTransfer(vx, gain, float(wn), float(zeta), b1 / b0)


def fit_yaw_transfer(t: np.ndarray, delta: np.ndarray, yaw_rate: np.ndarray, vx: float,
                     guess: YawTransfer, zero_time_constant: float | None = None) -> YawTransfer:
    """Least-squares fit of G (1 + T s) / (s^2/wn^2 + 2 zeta s/wn + 1) to a measured yaw-rate
    response ``yaw_rate`` to the road-wheel angle ``delta`` (same time base ``t``).

    With ``zero_time_constant`` given, T is held there and only G, wn, zeta are fitted. A
    free T is ill-conditioned on a step response: the zero and the pole pair trade off
    (a faster rise from T can be had from a higher wn), so wn comes out anywhere along a
    valley of near-equal residuals. The zero of the bicycle model, T = b1/b0 = m lf vx / (Cr l)
    (``yaw_transfer``; Cr the rear axle's cornering stiffness), depends only on mass, lf, l
    and Cr; holding it at the analytic value is the usual way to
    identify wn and zeta from a step (the consistency check in tests/test_validate_linear_range
    shows this fit returns the analytic wn, zeta of the model's own simulated response)."""
    from scipy.optimize import least_squares   # 0.8 s to import: only for a fit

    fixed = zero_time_constant is not None

    def model(x):
        g, wn, z = x[:3]
        tz = zero_time_constant if fixed else x[3]
        return YawTransfer(vx, g, wn, z, tz).step_response(t, delta)

    x0 = [guess.gain, guess.natural_frequency, guess.damping]
    lo, hi = [0.0, 0.5, 0.05], [100.0, 100.0, 5.0]
    if not fixed:
        x0, lo, hi = x0 + [guess.zero_time_constant], lo + [0.0], hi + [5.0]
    scale = max(np.max(np.abs(yaw_rate)), 1e-9)
    r = least_squares(lambda x: (model(x) - yaw_rate) / scale, x0, bounds=(lo, hi))
    g, wn, z = r.x[:3]
    tz = zero_time_constant if fixed else r.x[3]
    return YawTransfer(vx, float(g), float(wn), float(z), float(tz))
