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
from controllers.estimators.friction.plugin import COMMON_SIGNALS, FrictionEstimator, FrictionOptions, SageHusaOptions
from vehsim.ecu_api import Signal, param


@dataclass(frozen=True, kw_only=True)
class UkfFrictionOptions(FrictionOptions):
    measurements: str = param("both", choices=MEASUREMENT_SETS,
                              doc="longitudinal: z_x (eq 12); combined: z_xy (eq 13); both: z_x and z_xy's last four")


@dataclass(frozen=True, kw_only=True)
class AukfFrictionOptions(SageHusaOptions, UkfFrictionOptions):
    pass


class UkfFriction(FrictionEstimator):
    """Conventional UKF: fixed Q and R (the nominal noise of each channel)."""

    Options = UkfFrictionOptions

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
        self._kf = FrictionUKF(self._model, o.adaptive_settings(o.measurements), self._period, o.mu_initial)

    def _signals(self):
        return {"noise_scale": self._kf.noise_scale}
