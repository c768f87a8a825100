"""filterpy's unscented Kalman filter on the friction random walk, with Sage-Husa noise
adaptation (seed 000 eqs 14-16) and per-wheel hold, and the IMM of two of them (eqs 21-28).

The algebra is filterpy's: :class:`FrictionUKF` is an ``UnscentedKalmanFilter`` (Merwe scaled
sigma points and weights, the unscented transform, its update) and the IMM is filterpy's
``IMMEstimator``, whose mixing, likelihood weighting and fusion are eqs 21-28. What this module
adds around them:

* the predict of a random walk in closed form (the unscented transform of the identity is x,
  P + Q exactly) and the sigma points built in one array operation;
* the measurement model of a whole sigma-point set in one vectorised call (the forces of
  every sigma point and wheel at once: :func:`.model.predict`), served to filterpy's update
  row by row; the update's argument is the :class:`Measurement` of the tick (operating point
  and the wheels held), so ``IMMEstimator.update`` can hand one to filters of different
  measurement sets;
* Sage-Husa: before the gain is formed, the innovation z~ = z - z^ (eq 14), the weight
  d = (1 - b) / (1 - b^(k+1)) (eq 15) and R <- (1 - d) R + d (z~ z~^T - P_zz) (eq 16), with P_zz
  the unscented transform's covariance of the predicted measurement without R (the innovation
  covariance is P_zz + R); then the symmetric positive-definite projection (eigenvalues
  clipped to [r_floor, r_ceiling] in units of the nominal noise variance);
* per-wheel hold: a wheel whose excitation is too low keeps its prior estimate and variance and
  loses its correlations (a block-diagonal split of a PSD matrix stays PSD); every variance
  is capped at its initial value, so a long hold neither drifts nor leaves the filter stiff;
* the estimate clipped to the physical range after each update, and from below to the
  friction each wheel is seen to use (``Measurement.mu_floor``);
* the log-likelihood of eq 25 from the Cholesky factor of S (filterpy's uses scipy's
  multivariate normal: 0.35 ms a call).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform

from controllers.estimators.friction.model import (N_STATE, FrictionModel, NoiseModel, OperatingPoint, measured,
                                                   noise_sigma, predict)

SIZE = {"longitudinal": 5, "combined": 5, "both": 9}   # channels of each measurement set

MU_FLOOR = 0.02   # sigma points below this friction are evaluated at it (a road has mu > 0)


@dataclass(frozen=True, eq=False)
class Measurement:
    """What every filter is updated with at one tick: the operating point, the wheels held
    and the lowest friction each wheel can have (``mu_floor`` (4,): what it is seen to use)."""

    op: OperatingPoint
    held: np.ndarray
    mu_floor: np.ndarray | None = None


@dataclass(frozen=True)
class FilterSettings:
    """One filter's settings: measurement set, the noise model of its channels, the
    random-walk std ``walk`` [1/sqrt(s)] of mu, its initial std ``sigma0`` [-] and range
    [mu_min, mu_max]; for Sage-Husa (``adaptive``) the forgetting factor ``b`` and the
    eigenvalue bounds of R in units of the nominal noise variance."""

    measurements: str
    noise: NoiseModel
    walk: float
    sigma0: float
    mu_min: float
    mu_max: float
    adaptive: bool = False
    forgetting: float = 0.98
    r_floor: float = 0.01
    r_ceiling: float = 1e4


class SigmaPoints(MerweScaledSigmaPoints):
    """filterpy's Merwe scaled sigma points and weights, the points built in one array
    operation (x +- rows of the upper factor of (lambda + n) P; filterpy loops over them and
    takes scipy's Cholesky, about 3x slower)."""

    def sigma_points(self, x, P):
        n = self.n
        lambda_ = self.alpha ** 2 * (n + self.kappa) - n
        upper = np.linalg.cholesky((lambda_ + n) * P).T
        return np.vstack([x, x + upper, x - upper])


def _random_walk(x: np.ndarray, dt: float) -> np.ndarray:
    """Eq 11, x(k+1) = I x(k) + xi(k): filterpy's constructor wants an fx; FrictionUKF.predict
    takes the exact shortcut instead of transforming sigma points through it."""
    return x


class FrictionUKF(UnscentedKalmanFilter):
    """filterpy's UKF on mu = [mu_fl, mu_fr, mu_rl, mu_rr] (eqs 10-11) with the ECU model's
    measurement set (eq 12, 13 or both); Sage-Husa adaptive when ``settings.adaptive``."""

    def __init__(self, model: FrictionModel, settings: FilterSettings, period: float, mu0: float):
        s = settings
        # kappa = 3 - n (Julier): the points at +-sqrt(3) sigma; wider ones reach frictions near 0
        # where the tyre model is far from linear, and the first updates jump
        points = SigmaPoints(N_STATE, alpha=1.0, beta=2.0, kappa=3.0 - N_STATE)
        super().__init__(dim_x=N_STATE, dim_z=SIZE[s.measurements], dt=period, hx=None, fx=_random_walk, points=points)
        self.model, self.settings = model, s
        self.x = np.full(N_STATE, mu0)
        self.P = np.eye(N_STATE) * s.sigma0 ** 2
        self.Q = np.eye(N_STATE) * s.walk ** 2 * period
        self.R = np.eye(self._dim_z)       # the channels are scaled by their noise std at each update
        self.updates = 0                   # k of eq 15

    def cross_variance(self, x, z, sigmas_f, sigmas_h):
        """P_xz = sum_i Wc_i (X_i - x)(Z_i - z)^T, vectorised (filterpy loops over sigma points)."""
        return np.einsum("i,ij,ik->jk", self.Wc, sigmas_f - x, sigmas_h - z)

    def predict(self, dt=None, UT=None, fx=None, **fx_args):
        """The random walk (eq 11): the unscented transform of the identity returns x and P
        exactly, so the prior is x, P + Q, capped (a long hold grows no variance beyond the
        initial one: D P D with D <= 1 stays PSD), and its sigma points."""
        cap = self.settings.sigma0 ** 2
        self.P = self.P + self.Q
        d = np.sqrt(np.minimum(1.0, cap / np.maximum(np.diag(self.P), 1e-300)))
        if np.any(d < 1.0):
            self.P = self.P * np.outer(d, d)
        self.sigmas_f = self.points_fn.sigma_points(self.x, self.P)
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()

    def update(self, meas: Measurement, R=None, UT=None, hx=None, **hx_args):
        """One update with the tick's measurement (the IMM calls it with the same argument for
        each of its filters); the wheels in ``meas.held`` keep their prior."""
        s, op = self.settings, meas.op
        prior_x, prior_p = self.x.copy(), self.P.copy()
        h, stiffness = predict(np.maximum(self.sigmas_f, MU_FLOOR), op, self.model, s.measurements)
        sigma = noise_sigma(s.measurements, s.noise, op, self.model, stiffness)
        sigmas_h = h / sigma
        z = measured(op, s.measurements) / sigma
        if s.adaptive:
            self._adapt_noise(z, sigmas_h)
        rows = iter(sigmas_h)
        super().update(z, R=self.R, hx=lambda _: next(rows))
        held = np.flatnonzero(meas.held)
        if held.size:
            self.x[held] = prior_x[held]
            keep = np.diag(prior_p)[held]
            self.P[held, :] = 0.0
            self.P[:, held] = 0.0
            self.P[held, held] = keep
        lo = s.mu_min if meas.mu_floor is None else np.maximum(s.mu_min, meas.mu_floor)
        np.clip(self.x, lo, s.mu_max, out=self.x)
        self.x_post, self.P_post = self.x.copy(), self.P.copy()
        self.updates += 1

    def _adapt_noise(self, z: np.ndarray, sigmas_h: np.ndarray) -> None:
        """Sage-Husa (eqs 14-16) and the SPD projection of R."""
        s = self.settings
        z_pred, p_zz = unscented_transform(sigmas_h, self.Wm, self.Wc)   # without R
        innovation = z - z_pred                                            # eq 14
        b = s.forgetting
        d = (1.0 - b) / (1.0 - b ** (self.updates + 1))                   # eq 15
        r = (1.0 - d) * self.R + d * (np.outer(innovation, innovation) - p_zz)   # eq 16
        w, v = np.linalg.eigh(0.5 * (r + r.T))
        self.R = (v * np.clip(w, s.r_floor, s.r_ceiling)) @ v.T

    @property
    def log_likelihood(self) -> float:
        """log N(y; 0, S) (eq 25), from the Cholesky factor of S."""
        if self._log_likelihood is None:
            self._log_likelihood = _gaussian_log_density(self.y, self.S)
        return self._log_likelihood

    @property
    def noise_scale(self) -> float:
        """The adapted measurement noise, mean of R's diagonal in units of the nominal variance."""
        return float(np.mean(np.diag(self.R)))



def _gaussian_log_density(y: np.ndarray, cov: np.ndarray) -> float:
    """log N(y; 0, cov) from the Cholesky factor (filterpy's goes through scipy: 0.35 ms a call)."""
    chol = np.linalg.cholesky(cov)
    white = np.linalg.solve(chol, y)
    return float(-0.5 * white @ white - np.log(np.diag(chol)).sum() - 0.5 * len(y) * math.log(2 * math.pi))
