"""Axle lateral forces from the ECU's tyre model at the measured motion (an open-loop tyre
observer: no filter state that can run away).

The tyre-force EKF reads the forces from a filter whose model must match the car; past the
front tyres' peak at low friction after a motor fault it no longer does (seed 003's M4 case
with a first-order SMC: front force 2.4 kN against the truth's 0.6 kN). Here the forces are the
planar model's (seed 000 eqs 1-5, ``controllers.estimators.state.estimation_model.planar_forces``)
evaluated at what is measured or estimated without a tyre model: the sideslip of a kinematic
estimator (:mod:`controllers.estimators.state.kinematic_sideslip`), the gyro's yaw rate, the
steer sensors' road-wheel angles, the accelerometer's ax, ay for the loads (eq 5), the speed
estimate, the road friction (calibration rule) and the tyre file's nominal cornering
stiffnesses. Its error is the tyre model's at the right slip angles (pure lateral slip: a wheel
that also transmits a large longitudinal force makes less lateral force than it says).
Measured on the M4 case with MPC + SMC: 190-210 N RMS per axle. The force and yaw balances
(m a_y, Iz dr/dt) were tried instead: 390-420 N RMS, the differentiated gyro's noise, and a
first-order SMC that cancels the tyre moment with them doubles its chattering.
"""

from __future__ import annotations

import numpy as np

from controllers.common.planar import lateral_acceleration
from controllers.estimators.state.estimation_model import (AX, AY, BETA, CF, CR, DELTA, DELTA_R, MU, N_INPUT,
                                                            N_STATE, SPEED, R, PlanarTrackParams, planar_forces)
from vehsim.ecu_api import Input, PluginContext, RateOptions, Signal


class ModelAxleForces:
    """Fy front and rear axle [N] (tyre axes, two tyres each) from the planar Magic Formula
    model at the kinematic sideslip (module docstring)."""

    Options = RateOptions
    INPUTS = (Input("vx", "m/s", "speed estimate"), Input("beta", "rad", "sideslip estimate"),
              Input("mu", "-", "road friction under each wheel", per_wheel=True, optional=True))
    OUTPUTS = (Signal("fy_front", "N", "front axle lateral force"), Signal("fy_rear", "N", "rear axle lateral force"))
    SIGNALS = ()

    def __init__(self, options: RateOptions = RateOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        self._params = PlanarTrackParams.from_calibration(ctx.calibration)
        self._friction = ctx.calibration.friction
        self._roll_grad = self._params.planar.roll_gradient
        self._x = np.zeros(N_STATE)
        self._x[CF], self._x[CR] = self._params.nominal_stiffness
        self._u = np.zeros(N_INPUT)

    def update(self, t, sensors, inputs, last_command):
        x, u = self._x, self._u
        x[R], x[BETA] = sensors.yaw_rate, inputs["beta"]
        steer = sensors.steer
        u[DELTA], u[DELTA_R] = 0.5 * (steer[0] + steer[1]), 0.5 * (steer[2] + steer[3])
        u[SPEED], u[AX] = inputs["vx"], sensors.ax
        u[AY] = lateral_acceleration(sensors.ay, self._roll_grad)
        u[MU] = float(np.mean(self._friction(inputs.get("mu"))))
        fyf, fyr, _, _ = planar_forces(x, u, self._params)
        return {"fy_front": float(fyf), "fy_rear": float(fyr)}
