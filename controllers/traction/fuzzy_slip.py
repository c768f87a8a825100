r"""Seed 001's per-wheel fuzzy slip controller (SAE 2002-01-1588, Tahami et al., "Slip
controller", figure 8): torque weakening that keeps each tyre in its stable slip range.

"The additional torque applied by the yaw controller may saturate the tire force, hence a slip
ratio controller is required ... The inputs to the controller are the wheel slip and the wheel
angular acceleration. The Fuzzy rules regard the latter input as a virtual criterion for the
direction of slip variations. The output of the controller is the amount of torque weakening."

A layer after the allocation (ActuatorCommand -> ActuatorCommand). For each wheel i, in the
direction of its commanded motor torque T_i (s_i = sgn T_i: +1 driving, -1 braking):

    lambda_i = max(s_i kappa_i, 0)          slip magnitude in the torque's direction [-]
    a_i      = s_i omega_dot_i              wheel angular acceleration in the slip-increasing
                                            direction [rad/s^2] (spinning up when driving,
                                            locking when braking)
    w*_i     = W(lambda_i, a_i)             fuzzy weakening in [0, 1]
    w_i      = max(w*_i, w*_i + (w_prev,i - w*_i) exp(-T / tau_r))     instant attack,
                                            first-order release (exact exponential)
    T_out,i  = (1 - w_i) T_i

``kappa`` is the slip estimate (``wheel_slip``'s ISO slip, + driving, - braking; bound as an
input), omega_dot the sensor frame's ``wheel_accel``. Only the motor torques are weakened: the
seed's case brakes with regeneration only, and the friction-brake pressures pass through, as
do the steer angles. w_i is reset when the wheel's torque changes direction (a weakening
learned for braking says nothing about driving).

Why the release: the fuzzy map is static, so a weakened wheel's slip falls within a few tens of
ms, W drops, the full torque returns and the wheel slips again: a limit cycle at the control
rate that chatters the motor torque. Attack is immediate (a tyre saturates within tens of ms),
release follows a first-order lag of ``release_time_constant`` (0.15 s: several times the
few-hundredths of a second a weakened wheel needs to recover its slip, short against the
second-long braking or cornering event), so torque comes back smoothly and the wheel settles
near the slip where the weakened torque matches the road's grip.

Design made here: the seed's rule table (table 2) and membership functions (figure 9) were lost
from the text, so they are designed in this module (Ruspini partitions, zero-order Sugeno,
product AND, :mod:`controllers.common.fuzzy`; simpful is the reference inference, tabulated
as an exact :class:`RuleSurface`).

* Slip magnitude lambda: ZE SM MD LG VL over ``slip_breakpoints`` (0.06, 0.10, 0.14, 0.25,
  0.5). The ECU's tyre (ev_225_55R17) peaks at slip 0.13 front / 0.14 rear at the static load
  on the tyre file's own friction, so ZE (w = 0) holds below 0.06 whatever the acceleration,
  weakening starts between 0.06 and 0.10 only when the slip is rising, and MD sits at the
  peak. (On low mu the Magic Formula's peak moves to smaller slip, 0.04 at mu 0.3, with a flat
  decline beyond it: these absolute breakpoints, which know nothing of mu, then let the tyre run
  past its peak but keep it from locking. Measured in scenarios/split_mu_braking_fuzzy.toml:
  the rear-left wheel on snow settles at a slip of about -0.26 with w about 0.6, where the ECU
  tyre gives 68 % of its peak force, against 54 % locked; the lateral grip it keeps is what
  the seed's slip controller is for. Scaling the breakpoints with a friction estimate would
  keep it nearer its peak; seed 001 has no friction estimator.)
* Acceleration a: DEC ZE INC (slip falling, steady, rising) over (-a0, 0, a0), a0 =
  ``accel_scale`` 50 rad/s^2 (16 m/s^2 at the rim: beyond what a rolling wheel sees while the
  car brakes or accelerates at mu 1; a locking wheel on snow decelerates at 100 - 300 rad/s^2).
* Output w: Z 0, S 0.25, M 0.5, L 0.75, F 1. Table 2 (designed here)::

      lambda \ a   DEC   ZE   INC
      ZE           Z     Z    Z
      SM           Z     Z    S
      MD           Z     S    M
      LG           S     M    L
      VL           M     L    F

  w is non-decreasing in both inputs: more slip, or slip growing faster, weakens more; a
  recovering wheel (DEC) is weakened one step less.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.fuzzy import Partition, RuleSurface, SugenoDesign, infer, simpful_system
from vehsim.ecu_api import ActuatorCommand, ConfigError, Input, PluginContext, RateOptions, Signal, param

SLIP_TERMS = ("ZE", "SM", "MD", "LG", "VL")
ACCEL_TERMS = ("DEC", "ZE", "INC")
WEAKEN_TERMS = ("Z", "S", "M", "L", "F")
# Table 2 as designed here (the seed's was lost). Rows: slip terms, columns: acceleration terms.
SLIP_TABLE = (              # lambda \ a:  DEC   ZE    INC
    ("Z", "Z", "Z"),        # ZE
    ("Z", "Z", "S"),        # SM
    ("Z", "S", "M"),        # MD
    ("S", "M", "L"),        # LG
    ("M", "L", "F"),        # VL
)


@dataclass(frozen=True, kw_only=True)
class FuzzySlipOptions(RateOptions):
    slip_breakpoints: tuple[float, float, float, float, float] = param(
        (0.06, 0.10, 0.14, 0.25, 0.5), unit="-", lo=0.0, hi=0.99,
        doc="|slip| partition ZE SM MD LG VL: peaks p1 < ... < p5")
    accel_scale: float = param(50.0, unit="rad/s^2", lo=0.1, hi=1e4,
                               doc="a0: wheel acceleration of the INC / DEC peaks")
    weakening_levels: tuple[float, float, float, float, float] = param(
        (0.0, 0.25, 0.5, 0.75, 1.0), unit="-", lo=0.0, hi=1.0, doc="w of the output terms Z S M L F")
    release_time_constant: float = param(0.15, unit="s", lo=0.0, hi=10.0,
                                         doc="first-order release of the weakening (attack is instant)")
    inference: str = param("surface", choices=("surface", "simpful"),
                           doc="tabulated rule surface, or simpful called every update")

    def validate(self, source, prefix):
        p = self.slip_breakpoints
        if not all(a < b for a, b in zip(p[:-1], p[1:])):
            raise ConfigError(source, f"{prefix}.slip_breakpoints", list(p), "must increase")
        w = self.weakening_levels
        if not all(a <= b for a, b in zip(w[:-1], w[1:])):
            raise ConfigError(source, f"{prefix}.weakening_levels", list(w), "must not decrease")


def slip_design(o: FuzzySlipOptions = FuzzySlipOptions()) -> SugenoDesign:
    """Table 2's system: slip magnitude LAMBDA, acceleration ACC [rad/s^2] -> weakening W."""
    slip = Partition("LAMBDA", SLIP_TERMS, tuple(o.slip_breakpoints), 1.0)
    a0 = o.accel_scale
    acc = Partition("ACC", ACCEL_TERMS, (-a0, 0.0, a0), 100.0 * a0, -100.0 * a0)
    return SugenoDesign((slip, acc), "W", tuple(zip(WEAKEN_TERMS, o.weakening_levels)), SLIP_TABLE)


def slip_inputs(torque: float, kappa: float, wheel_accel: float) -> tuple[float, float]:
    """One wheel's slip magnitude [-] and acceleration [rad/s^2] in the direction of its torque
    [N m]: zero slip and acceleration without torque, zero slip against the torque's direction;
    a non-finite slip or acceleration (before the estimate starts) counts as zero."""
    s = 1.0 if torque > 0.0 else (-1.0 if torque < 0.0 else 0.0)
    k = kappa if math.isfinite(kappa) else 0.0
    a = wheel_accel if math.isfinite(wheel_accel) else 0.0
    return max(s * k, 0.0), s * a


def released(w_target: float, w_prev: float, decay: float) -> float:
    """Instant attack, first-order release: max(w*, w* + (w_prev - w*) decay), decay = exp(-T/tau)."""
    return max(w_target, w_target + (w_prev - w_target) * decay)


class FuzzySlip:
    """Seed 001: per-wheel fuzzy torque weakening from the slip and the wheel acceleration."""

    Options = FuzzySlipOptions
    INPUTS = (Input("kappa", "-", "longitudinal slip of each wheel (+ driving, - braking)", per_wheel=True),)
    SIGNALS = (Signal("weakening", "-", "torque weakening w (output = (1 - w) x command)", per_wheel=True),)
    ACCEPTS = (ActuatorCommand,)
    PRODUCES = ActuatorCommand

    def __init__(self, options: FuzzySlipOptions = FuzzySlipOptions()):
        self.options, self.rate_hz = options, options.rate_hz
        self._design = slip_design(options)
        if options.inference == "surface":
            self._weakening = RuleSurface(self._design).scalar
        else:
            fs = simpful_system(self._design)
            self._weakening = lambda x, y: infer(fs, self._design, x, y)

    def reset(self, ctx: PluginContext) -> None:
        tau = self.options.release_time_constant
        self._decay = math.exp(-ctx.period / tau) if tau > 0.0 else 0.0
        self._w = [0.0] * 4
        self._sign = [0.0] * 4

    def update(self, t, sensors, inputs, upstream: ActuatorCommand, demand):
        # four wheels as Python floats: a loop of scalars costs less than a dozen 4-element ufuncs
        torque = upstream.torque.tolist()
        target = [self._weakening(*slip_inputs(q, k, a))
                  for q, k, a in zip(torque, inputs["kappa"].tolist(), sensors.wheel_accel.tolist())]
        out_torque = [0.0] * 4
        for i, q in enumerate(torque):
            sign = math.copysign(1.0, q) if q != 0.0 else 0.0
            w_prev = self._w[i] if sign == self._sign[i] else 0.0    # a new direction starts afresh
            w = min(max(released(target[i], w_prev, self._decay), 0.0), 1.0)
            self._w[i], self._sign[i], out_torque[i] = w, sign, (1.0 - w) * q
        out = ActuatorCommand(torque=np.array(out_torque), brake_pressure=upstream.brake_pressure,
                              steer_front=upstream.steer_front, steer_rear=upstream.steer_rear)
        return out, {"weakening": np.array(self._w)}
