r"""Model following control (MFC, Hori 2004; seed 002 section 2.5.4, eq 2.17, figure 2.14): the
wheel is made to follow a model of itself in adhesion, by feeding the speed it runs ahead of
that model back against the torque demand.

A layer after the allocation (ActuatorCommand -> ActuatorCommand); no vehicle speed, no slip.
Eq 2.17 (Hori): the inertia the wheel feels falls with its slip lambda,

    M_actual ~ M_wheel + M_body (1 - lambda),   as a rotational inertia  J + r^2 M (1 - lambda)

so in adhesion (lambda = 0) the wheel turns like J_n = J + M r^2
(:func:`~controllers.common.wheel_dynamics.adhesion_inertia`, M the wheel's
:func:`~controllers.common.wheel_dynamics.equivalent_mass` share of the car), and a spinning
tyre leaves it J alone: "a rapid increase in wheel velocity ... observed as a decrease in wheel
inertia". Figure 2.14 is lost from the text; reconstructed here in Hori's standard form (the
block diagram of Hori, Toyoda & Tsuruoka 1998 / Hori 2004), for each wheel in the direction s =
sgn T* of its demand T* (driving and braking mirror images; brake pressures and steer pass):

    model       J_n d omega_m / dt = T                   T the measured wheel torque (below)
    error       tau dz/dt = (omega - omega_m) - z        first-order low-pass of the speed error
    control     T_out = s max(|T*| - K_p max(s z, 0), 0)

* K_p (``gain``) [N m s/rad]: torque taken off per rad/s the wheel runs ahead of its adhesion
  model; tau (``time_constant``) [s]: the low-pass of that error in the feedback path (Hori's
  noise filter of the encoder speed). The seed quotes K_p = 20, tau = 0.1 s ("slip ratio <=
  0.4"): the defaults, in these units (the seed gives none; N m and rad/s are the motor's own).
* T, the model's input, is the *measured* torque (``motor_torque`` net of the friction brake,
  :func:`controllers.traction.mtte.measured_wheel_torque`) by the trapezoid of its samples: the
  model then turns with what actually drove the wheel, in phase with the measured speed (the
  command leads it by the motor lag); Hori drives the model with the motor's torque.
* Drift: the model is a pure integrator, so a model error (drag, rolling resistance, a grade,
  the mass share) would accumulate. Those that slow the wheel make it fall *behind* its model
  (s z < 0), which slip never does; then the model is re-synced by the filtered error (omega_m +=
  z, z = 0), so z only ever measures speed gained beyond adhesion. An error that speeds the
  wheel (a downhill grade, a car lighter than calibrated) is not removed and reads as slip: MFC's
  known sensitivity to its model. Without demand, or when it changes direction, the model
  restarts at the measured speed.

What the loop does (derived here, tests/test_mfc.py checks it): with the wheel spinning against a
tyre force F, e = omega - omega_m obeys e_dot = (1/J - 1/J_n) T - r F / J and the closed loop is
tau s^2 + s + beta K_p = 0, beta = 1/J - 1/J_n: omega_n = sqrt(beta K_p / tau), zeta = 1 / (2
sqrt(beta K_p tau)); 12.7 rad/s and 0.39 on seed000_ev (J 1.2 kg m^2): the under-damped torque
the seed reports for MFC. It settles where the wheel accelerates like its model (type 1 in
acceleration): T = r F J_n / (J_n - J), with the wheel a slip *speed* e_ss = (|T*| - T) / K_p
ahead of it. So MFC bounds the slip speed, in proportion to the demand's excess over the grip,
rather than holding a slip ratio: with K_p = 20 a 300 N m excess is 15 rad/s, 5 m/s at the rim.

**Coordination**: as MTTE (:class:`controllers.traction.mtte.YawCoordination`), at
``yaw_moment_limit`` 1000 N m by the same reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.wheel_dynamics import adhesion_inertia, equivalent_mass
from controllers.passthrough import CommandFromDriver
from controllers.traction.mtte import ONES, YawCoordination, measured_wheel_torque
from vehsim.ecu_api import (
    ActuatorCommand,
    DriverDemand,
    PluginContext,
    RateOptions,
    Signal,
    param,
)


@dataclass(frozen=True, kw_only=True)
class MfcOptions(RateOptions):
    rate_hz: float = param(1000.0, unit="Hz", lo=0.1, hi=10000.0,
                           doc="update rate (in-wheel motors respond within ms)")
    gain: float = param(20.0, unit="N m s/rad", lo=0.0, hi=1e5,
                        doc="K_p: torque taken off per rad/s the wheel runs ahead of its adhesion model")
    time_constant: float = param(0.1, unit="s", lo=0.0, hi=10.0,
                                 doc="tau: low-pass of the model-following speed error in the feedback path")
    yaw_moment_limit: float = param(1000.0, unit="N m", lo=0.0, hi=math.inf, finite=False,
                                    doc="largest yaw moment the reductions may add (inf: off)")
    pressure_deadband: float = param(1.0, unit="bar", lo=0.0, hi=50.0,
                                     doc="measured brake pressure up to this counts as none")


class AdhesionModel:
    """Per wheel, the nominal wheel on its adhesion inertia (eq 2.17 at lambda = 0) driven by the
    measured torque, and the low-passed speed error z = LPF(omega - omega_m) [rad/s], re-synced
    when the wheel falls behind its model in the torque's direction s (module notes)."""

    def __init__(self, period: float, time_constant: float):
        self.period = period
        self.keep = math.exp(-period / time_constant) if time_constant > 0.0 else 0.0   # exact pole
        self.speed, self.error, self._torque = [math.nan] * 4, [0.0] * 4, [0.0] * 4

    def sync(self, i: int, wheel_speed: float, torque: float) -> None:
        """Wheel i's model restarts at the measured speed, with no error."""
        self.speed[i], self.error[i], self._torque[i] = wheel_speed, 0.0, torque

    def advance(self, i: int, wheel_speed: float, torque: float, inertia: float, s: float) -> float:
        """One period for wheel i (torque [N m] by the trapezoid of its samples, inertia J_n
        [kg m^2]); returns s z >= 0 [rad/s]."""
        if not (math.isfinite(self.speed[i]) and math.isfinite(wheel_speed)):
            self.sync(i, wheel_speed, torque)
            return 0.0
        self.speed[i] += self.period * 0.5 * (torque + self._torque[i]) / inertia
        self._torque[i] = torque
        z = self.keep * self.error[i] + (1.0 - self.keep) * (wheel_speed - self.speed[i])
        if s * z < 0.0:                   # behind its adhesion model: re-sync by the filtered error
            self.speed[i] += z
            z = 0.0
        self.error[i] = z
        return s * z


class ModelFollowing:
    """Hori's model following control per wheel (module notes)."""

    Options = MfcOptions
    INPUTS = ()
    SIGNALS = (
        Signal("model_speed", "rad/s", "omega_m: the wheel's adhesion model (eq 2.17, lambda = 0)", per_wheel=True),
        Signal("feedback_torque", "N m", "torque taken off the demand (output = demand - this)", per_wheel=True),
        Signal("yaw_scale", "-", "yaw-moment coordination factor applied to the wheel", per_wheel=True),
    )
    ACCEPTS = (ActuatorCommand, DriverDemand)     # a DriverDemand: the pass-through's command
    PRODUCES = ActuatorCommand

    def __init__(self, options: MfcOptions = MfcOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        self._as_command = CommandFromDriver(ctx)
        self._yaw = YawCoordination(ctx, self.options.yaw_moment_limit)
        self._model = AdhesionModel(ctx.period, self.options.time_constant)
        self._out = [0.0] * 4
        self._sign = [0.0] * 4

    def update(self, t, sensors, inputs, upstream: ActuatorCommand, demand):
        upstream = self._as_command(upstream)
        o, model, w = self.options, self._model, self._yaw.wheel
        measured = measured_wheel_torque(sensors, w.brake_gain, o.pressure_deadband, self._out)
        j_n = adhesion_inertia(w.inertia, w.radius, equivalent_mass(measured, w.mass)).tolist()
        requested = upstream.torque.tolist()
        out, feedback = [0.0] * 4, [0.0] * 4
        for i, (q, speed) in enumerate(zip(requested, sensors.wheel_speed.tolist())):
            s = 1.0 if q > 0.0 else (-1.0 if q < 0.0 else 0.0)
            if s == 0.0 or s != self._sign[i]:
                model.sync(i, speed, measured[i])
                ahead = 0.0
            else:
                ahead = model.advance(i, speed, measured[i], j_n[i], s)
            self._sign[i] = s
            reduced = max(abs(q) - o.gain * ahead, 0.0)
            out[i] = s * reduced
            feedback[i] = q - out[i]
        self._out = out
        scale = self._yaw.factors(requested, out, upstream, sensors.wheel_speed)
        log = np.array([model.speed, feedback], float)
        return self._yaw.command(out, scale, upstream), {
            "model_speed": log[0], "feedback_torque": log[1], "yaw_scale": ONES if scale is None else scale}
