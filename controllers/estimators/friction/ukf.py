"""Road friction per wheel by one unscented Kalman filter: conventional (fixed Q, R) or Sage-Husa
adaptive (seed 000 section 2.1, eqs 14-16), on one measurement set (eq 12, 13 or both).

The two baselines of seed 000's comparison. See :mod:`.plugin` for the inputs, outputs, the
lateral velocity used and the hold at low excitation, :mod:`.model` for the measurement
models and :mod:`.filters` for the filter.
"""

from __future__ import annotations

from dataclasses import dataclass

from controllers.estimators.friction.filters import FrictionUKF
from controllers.estimators.friction.model import MEASUREMENT_SETS
from controllers.estimators.friction.plugin import COMMON_SIGNALS, FrictionEstimator, FrictionOptions
from vehsim.ecu_api import Signal, param


@dataclass(frozen=True, kw_only=True)
class UkfFrictionOptions(FrictionOptions):
    measurements: str = param("both", choices=MEASUREMENT_SETS,
                              doc="longitudinal: z_x (eq 12); combined: z_xy (eq 13); both: z_x and z_xy's last four")


@dataclass(frozen=True, kw_only=True)
class AukfFrictionOptions(UkfFrictionOptions):
    forgetting: float = param(0.98, unit="-", lo=0.95, hi=0.995, doc="Sage-Husa forgetting factor b (eq 15)")
    r_floor: float = param(0.25, unit="-", lo=1e-6, hi=1.0,
                           doc="smallest eigenvalue of R, in units of the nominal noise variance")
    r_ceiling: float = param(1e4, unit="-", lo=1.0, hi=1e8,
                             doc="largest eigenvalue of R, in units of the nominal noise variance")


class UkfFriction(FrictionEstimator):
    """Conventional UKF: fixed Q and R (the nominal noise of each channel)."""

    Options = UkfFrictionOptions
    SIGNALS = COMMON_SIGNALS

    def _build(self, ctx):
        o = self.options
        self._kf = FrictionUKF(self._model, o.settings(o.measurements), self._period, o.mu_initial)

    def _step(self, meas):
        self._kf.predict()
        self._kf.update(meas)

    def estimate(self):
        return self._kf.x.copy()

    def variance(self):
        return self._kf.P.diagonal().copy()


class AukfFriction(UkfFriction):
    """Sage-Husa adaptive UKF: R follows the innovations (eqs 14-16)."""

    Options = AukfFrictionOptions
    SIGNALS = COMMON_SIGNALS + (Signal("noise_scale", "-", "adapted R: mean of its diagonal / nominal"),)

    def _build(self, ctx):
        o = self.options
        settings = o.settings(o.measurements, True, o.forgetting, o.r_floor, o.r_ceiling)
        self._kf = FrictionUKF(self._model, settings, self._period, o.mu_initial)

    def _signals(self):
        return {"noise_scale": self._kf.noise_scale}
