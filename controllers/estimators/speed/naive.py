"""The naive speed estimate: the mean of the four wheel speeds times the calibrated radii.

The baseline every speed estimator is compared with. It is right when every wheel rolls
freely and wrong by the mean slip whenever the wheels drive or brake (metres per second in
a launch on snow or in hard braking).
"""

from __future__ import annotations

import numpy as np

from vehsim.ecu_api import PluginContext, RateOptions, Signal


class NaiveSpeed:
    """Mean wheel speed x the tyre's effective radius at the static load (no kinematics)."""

    Options = RateOptions
    INPUTS = ()
    OUTPUTS = (Signal("vx", "m/s", "CG forward speed: mean wheel speed x radius"),)
    SIGNALS = ()

    def __init__(self, options: RateOptions = RateOptions()):
        self.rate_hz = options.rate_hz
        self._radius = np.full(4, 0.3)

    def reset(self, ctx: PluginContext) -> None:
        self._radius = np.asarray(ctx.calibration.tyre.rolling_radius, float)

    def update(self, t, sensors, inputs, last_command):
        return {"vx": float(np.mean(sensors.wheel_speed * self._radius))}
