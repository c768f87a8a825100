"""Reference yaw rate and sideslip: what a yaw controller tracks and the metrics judge by.

Defined once here, on the ECU side; ``vehsim.metrics`` and ``vehsim.derived`` use them.

- :class:`YawReference`: seed 000 eqs 29-31, the steady-state yaw rate of the linear bicycle
  model bounded by the friction limit, gamma* = min(|gamma_ss|, 0.85 mu g / vx) sgn(delta_f)
  (seed 003 eqs 5, 7, 8 are the same with the factor 1).
- :class:`SideslipReference`: seed 003 eqs 6, 7, 9, the steady-state sideslip of the bicycle
  model bounded by the friction limit.

Stiffnesses are positive magnitudes C = -K [N/rad] (the seeds write F_y = K alpha, K < 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehsim.ecu_api import GRAVITY

SEED000_YAW_MARGIN = 0.85  # seed 000 eq 31: safety factor on the friction limit mu g / vx


@dataclass(frozen=True)
class YawReference:
    """Parameters of the seed 000 reference yaw rate (eqs 29-31).

    ``wheelbase`` l [m]; ``stability_factor`` K [s^2/m^2] of eq 29; ``margin`` the eq 31 factor
    (0.85 in the seed); ``gravity`` [m/s^2].
    """
    wheelbase: float
    stability_factor: float
    margin: float = SEED000_YAW_MARGIN
    gravity: float = GRAVITY

    @classmethod
    def from_axles(cls, mass: float, lf: float, lr: float, c_front: float, c_rear: float,
                   margin: float = SEED000_YAW_MARGIN) -> YawReference:
        """Eq 30, K = (m / l^2) (lf / K_r - lr / K_f).

        The seed's K_f, K_r are negative (its slip angles, eqs 36-37, make F_y = K alpha with
        K < 0); here ``c_front``, ``c_rear`` are the positive axle cornering stiffnesses
        C = -K [N/rad], so K = (m / l^2) (lr / C_f - lf / C_r) (> 0 for understeer).
        """
        if c_front <= 0 or c_rear <= 0:
            raise ValueError(f"cornering stiffnesses must be positive magnitudes [N/rad]; got "
                             f"c_front={c_front}, c_rear={c_rear} (the seed's K_f, K_r = -C)")
        l = lf + lr
        return cls(l, mass / l ** 2 * (lr / c_front - lf / c_rear), margin)

    @classmethod
    def from_bicycle(cls, model, margin: float = SEED000_YAW_MARGIN) -> YawReference:
        """From a :class:`controllers.common.bicycle.BicycleModel`: K = understeer gradient / wheelbase."""
        return cls(model.wheelbase, model.understeer_gradient / model.wheelbase, margin)

    def steady_state(self, delta_f, vx):
        """Eq 29: gamma_ss = vx delta_f / (l (1 + K vx^2)) [rad/s]."""
        vx = np.asarray(vx, dtype=float)
        return vx * np.asarray(delta_f, dtype=float) / (
            self.wheelbase * (1.0 + self.stability_factor * vx * vx))

    def limit(self, mu, vx):
        """Eq 31 bound margin mu g / vx [rad/s]; +inf at vx <= 0 (no bound at standstill)."""
        vx = np.asarray(vx, dtype=float)
        num = self.margin * np.asarray(mu, dtype=float) * self.gravity * np.ones_like(vx)
        return np.divide(num, vx, out=np.full(np.broadcast(num, vx).shape, np.inf),
                         where=vx > 0)

    def __call__(self, delta_f, vx, mu):
        """Eq 31: gamma* = min(|gamma_ss|, margin mu g / vx) sgn(delta_f) [rad/s]."""
        gss = self.steady_state(delta_f, vx)
        return np.minimum(np.abs(gss), self.limit(mu, vx)) * np.sign(delta_f)


@dataclass(frozen=True)
class SideslipReference:
    """Seed 003 eqs 6, 7, 9: the bicycle model's steady sideslip, bounded by friction.

    beta_d = (lr - m lf vx^2 / (C_r l)) delta_f / (l (1 + K vx^2))            (eq 6)
    |beta_d,max| <= mu g (lr / vx^2 - m lf / (C_r l))  (magnitude)            (eq 7)
    beta* = min(|beta_d|, |beta_d,max|) sgn(beta_d)                            (eq 9)

    Seed 003 writes eq 6 with ``+ m a_f vx^2 / (C_cr l)`` and its C_cr < 0; here ``c_rear`` is
    the positive axle stiffness [N/rad], hence the minus sign. ``lf``, ``lr`` [m], ``mass``
    [kg], ``stability_factor`` K [s^2/m^2] as in :class:`YawReference`. With pneumatic trails
    (``BicycleModel`` with ``aligning``) the axle forces act at lf' = lf - t_f and lr + t_r
    from the CG: the m lf vx^2 / (C_r l) term then reads m lf' vx^2 / (C_r L'),
    L' = lf' + lr + t_r (``moment_lf``, ``moment_wheelbase``; default lf and l).
    """

    mass: float
    lf: float
    lr: float
    c_rear: float
    stability_factor: float
    gravity: float = GRAVITY
    moment_lf: float | None = None
    moment_wheelbase: float | None = None

    @classmethod
    def from_bicycle(cls, model) -> SideslipReference:
        """From a :class:`controllers.common.bicycle.BicycleModel` (its K, rear stiffness and trails)."""
        lf_moment = model.lf - model.trail_front
        return cls(model.mass, model.lf, model.lr, model.c_rear, model.understeer_gradient / model.wheelbase,
                   moment_lf=lf_moment, moment_wheelbase=lf_moment + model.lr + model.trail_rear)

    def _rear_term(self) -> float:
        """m lf' / (C_r L') [s^2/m]: the rear axle's share of the speed-dependent sideslip."""
        lf = self.lf if self.moment_lf is None else self.moment_lf
        l = self.lf + self.lr if self.moment_wheelbase is None else self.moment_wheelbase
        return self.mass * lf / (self.c_rear * l)

    def steady_state(self, delta_f, vx):
        """Eq 6: beta_d [rad] at front road-wheel angle ``delta_f`` [rad] and speed ``vx`` [m/s]."""
        vx = np.asarray(vx, dtype=float)
        l = self.lf + self.lr
        num = self.lr - self._rear_term() * vx * vx
        return num * np.asarray(delta_f, dtype=float) / (l * (1.0 + self.stability_factor * vx * vx))

    def limit(self, mu, vx):
        """Eq 7: the largest |beta| the road allows [rad]; +inf at vx <= 0."""
        vx = np.asarray(vx, dtype=float)
        with np.errstate(divide="ignore"):
            bound = np.asarray(mu, dtype=float) * self.gravity * np.abs(
                self.lr / (vx * vx) - self._rear_term())
        return np.where(vx > 0, bound, np.inf)

    def __call__(self, delta_f, vx, mu):
        """Eq 9: beta* = min(|beta_d|, |beta_d,max|) sgn(beta_d) [rad]."""
        b = self.steady_state(delta_f, vx)
        return np.minimum(np.abs(b), self.limit(mu, vx)) * np.sign(b)
