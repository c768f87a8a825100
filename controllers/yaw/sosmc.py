"""Seed 003's second-order (super-twisting) sliding-mode yaw control with a disturbance
observer (eqs 28-40), pure functions and small state holders.

The sliding variable of eq 17 obeys ds/dt = a1 + b1 u1 (eq 28), u1 = dM the additional yaw
moment, b1 = 1 / Iz, a1 the tyre moment's and the references' contribution (eq 29, locally
bounded). The super-twisting law (eq 30, Levant's algorithm in Moreno's Lyapunov form)

    u1 = (-beta1 |s|^(1/2) sgn(s) + w - a1^) / b1,        dw/dt = -beta2 sgn(s)

drives s and ds/dt to zero in finite time with a control that is continuous (the sgn sits
under an integral: the chattering of the first-order law's switch is gone) when (eq 30)

    beta1 > 2,   beta2 > (beta1^3 + L^2 (4 beta1 - 8)) / (beta1 (4 beta1 - 8)),

L the bound of what the observer leaves of d a1 / dt, in the units of eq 31 (1/s^2 times
rad/s: the seed's a1 bar). The gains here are eq 30's beta1', beta2' (the seed's beta / b1).
The disturbance observer (eq 39, after the seed's ref. [29], Chen's nonlinear DOB on eq 28):

    a1^ = z + l s,   dz/dt = -l (z + l s + b1 u1)

converges to a slowly varying a1 with the rate l [1/s]; the law then only has to reject
what is left. The seed's eqs 31-40 are garbled in the source; these are the standard forms
they cite, and the condition of eq 30 is tested as stated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def gains_converge(beta1: float, beta2: float, bound: float) -> bool:
    """Eq 30's condition on the super-twisting gains for a disturbance-rate bound ``bound``."""
    if beta1 <= 2.0:
        return False
    return beta2 > (beta1 ** 3 + bound ** 2 * (4.0 * beta1 - 8.0)) / (beta1 * (4.0 * beta1 - 8.0))


@dataclass
class SuperTwisting:
    """The law's state: the integral w [rad/s^2] of -beta2 sgn(s)."""

    beta1: float
    beta2: float
    w: float = 0.0

    def control(self, s: float, a1_hat: float, b1: float, dt: float) -> float:
        """u1 [N m] at s [rad/s] (eq 30), then w advanced over ``dt`` [s] (explicit Euler)."""
        sign = (s > 0.0) - (s < 0.0)
        u = (-self.beta1 * math.sqrt(abs(s)) * sign + self.w - a1_hat) / b1
        self.w -= self.beta2 * sign * dt
        return u


@dataclass
class DisturbanceObserver:
    """Eq 39: a1^ = z + l s, dz/dt = -l (z + l s + b1 u1) (exact for constant a1)."""

    gain: float
    z: float = 0.0

    def estimate(self, s: float) -> float:
        return self.z + self.gain * s

    def advance(self, s: float, b1: float, u1: float, dt: float) -> None:
        """z over ``dt`` [s] by the exact step of its linear ODE at frozen s and u1."""
        target = -(self.gain * s + b1 * u1)
        self.z = target + (self.z - target) * math.exp(-self.gain * dt)
