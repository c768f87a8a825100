r"""Seed 001's fuzzy direct yaw-moment control (SAE 2002-01-1588, Tahami et al., "Controller
design", "Yaw rate controller", figure 6): a PD-type fuzzy controller of the yaw-rate error
whose output is the differential torque of the left and right motors.

Reference yaw rate, seed 001 eq 12 (the bicycle model's steady state, Gillespie [6]):

    r_d = (V / L) delta / (1 + K V^2 / L)                              (eq 12)

with V the vehicle speed (the ``vx`` input, a speed estimate: the ECU never reads the true
speed), delta the front road-wheel angle (measured steering-wheel angle / steering ratio), L
the wheelbase and K the understeer gradient [rad/(m/s^2)] of the ECU's calibration
(:class:`controllers.common.bicycle.BicycleModel`; eq 12 is
:meth:`YawReference.steady_state` with K / L as its stability factor). The seed's eq 12 has no
friction bound; option ``friction_bound`` applies seed 000's eq 31 (0.85 mu g / V, mu the mean
of ``Calibration.friction`` of the optional ``mu`` input) for studies that want it.

The controller ("the error e = r - r_d and the change in error are applied to a fuzzy
controller; the output ... is the deviation in the applied torque to the motors"):

    e   = r - r_d                                    r: the gyro's yaw rate [rad/s]
    de  = d e / dt through s / (tau s + 1)           filtered difference [rad/s^2]
                                                     (controllers.common.filters.FilteredDerivative)
    u   = F(e / e_scale, de / de_scale)              7 x 7 Sugeno table, u in [-1, 1]
    Mz  = mz_max u                                   [N m], + counterclockwise (ChassisDemand)

The seed's "differential torque to the driven wheels of the right and left sides" is the job
of the allocation below this layer (``even_allocation`` splits Mz into +-dF on the left and
right wheels); this layer produces the chassis demand, as every upper controller does. Fx =
driver torque / rolling radius, the front steer angle and the brake pedal pass through
(as :class:`controllers.demand.ChassisFromDriver`).

Design made here: the seed's rule table (table 1) and membership functions (figure 7) were lost
from the text, so they are designed in this module.

* Inputs: e / e_scale and de / de_scale, each a Ruspini partition of seven terms NB NM NS ZE
  PS PM PB, triangles peaking at -1, -2/3, ..., 2/3, 1, the outer two shoulders (flat beyond
  +-1) on the universe [-2, 2] (:meth:`Partition.symmetric`).
* Output: crisp singletons (zero-order Sugeno), the normalised yaw moment: ZE 0, PS/NS
  +-levels[0], PM/NM +-levels[1], PB/NB +-levels[2] (``output_levels``, default 0.2, 0.5, 1).
  Levels below the even 1/3, 2/3, 1 make the surface progressive: a small gain near zero
  error, where the gyro noise and the ordinary transient lag of the car live, and the full
  moment for large errors. (With the even levels the table below is exactly the saturated
  linear PD law e_n + de_n: Ruspini triangles reproduce their peaks.)
* Table 1 (designed here), the classic diagonal PD table with the sign of a correcting
  moment, cell = -sat(i + j) for the term indices i, j in -3..3 of e and de:

      e \ de  NB  NM  NS  ZE  PS  PM  PB
      NB      PB  PB  PB  PB  PM  PS  ZE
      NM      PB  PB  PB  PM  PS  ZE  NS
      NS      PB  PB  PM  PS  ZE  NS  NM
      ZE      PB  PM  PS  ZE  NS  NM  NB
      PS      PM  PS  ZE  NS  NM  NB  NB
      PM      PS  ZE  NS  NM  NB  NB  NB
      PB      ZE  NS  NM  NB  NB  NB  NB

  It is odd (F(-e, -de) = -F(e, de)), zero at zero and decreasing in e: a yaw rate above the
  reference (e > 0, the car turns too much to the left) gives a clockwise (negative) moment.
  The error rate damps: a large error that is already shrinking fast asks for less.

Tuning (the defaults; the one tuning of scenarios/stacks/fuzzy_dyc.toml for every seed 001
case), by reason: ``error_scale`` 0.05 rad/s (2.9 deg/s, the band in which production
stability controllers start to intervene) is a big error; the derivative time error_scale /
error_rate_scale is 0.05 s (``error_rate_scale`` 1 rad/s^2), with ``error_rate_time_constant``
0.05 s against the production gyro's noise (0.002 rad/s at 100 Hz: about 0.05 rad/s^2 in de, a
moment noise of about 100 N m rms when driving straight; measured 95 N m); ``mz_max`` 2000 N m
is +-600 N per wheel through the even allocation of seed000_ev (track 1.675 m), about what a
rear tyre on snow (0.3 x 2.4 kN = 725 N) can still carry. A first run with error_scale 0.1
rad/s left a larger steady yaw-rate error in split-mu braking (a PD law has no integral
action; lateral deviation -1.70 m against -1.47 m now, lane change 2.87 m against 2.96 m);
nothing was tuned per case after that.

Inference is simpful's (product AND, weighted average), tabulated once as an exact
:class:`RuleSurface` (a few us per update); ``inference = "simpful"`` calls simpful live.
Below ``min_speed`` the moment fades out linearly (zero at min_speed / 2): near a standstill
the reference and the yaw rate say nothing about stability and the motors' regeneration fades.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.bicycle import BicycleModel
from controllers.common.filters import FilteredDerivative
from controllers.common.fuzzy import SEVEN_TERMS, Partition, RuleSurface, SugenoDesign, infer, simpful_system
from controllers.common.reference import YawReference
from vehsim.ecu_api import (ChassisDemand, ConfigError, DriverDemand, Input, PluginContext, RateOptions, Signal,
                            param)


def pd_table(terms: tuple[str, ...] = SEVEN_TERMS) -> tuple[tuple[str, ...], ...]:
    """Table 1 as designed here: cell (i, j) = the term of -sat(i + j), i, j = term index - centre."""
    m = len(terms) // 2
    return tuple(tuple(terms[m + max(-m, min(m, -(i + j)))] for j in range(-m, m + 1)) for i in range(-m, m + 1))


@dataclass(frozen=True, kw_only=True)
class FuzzyDycOptions(RateOptions):
    error_scale: float = param(0.05, unit="rad/s", lo=1e-4, hi=10.0,
                               doc="yaw-rate error that is 'big' (PB): e / error_scale = 1")
    error_rate_scale: float = param(1.0, unit="rad/s^2", lo=1e-3, hi=100.0,
                                    doc="error rate that is 'big' (PB): de / error_rate_scale = 1")
    error_rate_time_constant: float = param(0.05, unit="s", lo=0.0, hi=2.0,
                                            doc="tau of the filtered difference de")
    mz_max: float = param(2000.0, unit="N m", lo=0.0, hi=1e5, doc="yaw moment at the output's PB")
    output_levels: tuple[float, float, float] = param(
        (0.2, 0.5, 1.0), unit="-", lo=0.0, hi=1.0, doc="|u| of the output terms S, M, B (increasing)")
    friction_bound: bool = param(False, doc="bound r_d by 0.85 mu g / vx (seed 000 eq 31; seed 001 has none)")
    min_speed: float = param(2.0, unit="m/s", lo=0.0, hi=50.0,
                             doc="below it the moment fades out (zero at half of it)")
    inference: str = param("surface", choices=("surface", "simpful"),
                           doc="tabulated rule surface, or simpful called every update")

    def validate(self, source, prefix):
        s, m, b = self.output_levels
        if not 0.0 < s < m < b:
            raise ConfigError(source, f"{prefix}.output_levels", list(self.output_levels),
                              "must increase: 0 < S < M < B")


def dyc_design(levels: tuple[float, float, float] = (0.2, 0.5, 1.0)) -> SugenoDesign:
    """The 7 x 7 system: normalised error E and error rate DE -> normalised yaw moment MZ."""
    e, de = Partition.symmetric("E"), Partition.symmetric("DE")
    s, m, b = levels
    values = tuple(zip(SEVEN_TERMS, (-b, -m, -s, 0.0, s, m, b)))
    return SugenoDesign((e, de), "MZ", values, pd_table())


def reference_yaw_rate(model: YawReference, delta_f: float, vx: float, mu: float | None) -> float:
    """Eq 12, r_d = vx delta_f / (L + K vx^2) [rad/s]; bounded by eq 31 when ``mu`` is given."""
    if mu is None:
        return float(model.steady_state(delta_f, vx))
    return float(model(delta_f, vx, mu))


def speed_fade(vx: float, min_speed: float) -> float:
    """1 above ``min_speed``, 0 below half of it, linear between."""
    if min_speed <= 0.0:
        return 1.0
    return min(max((abs(vx) - 0.5 * min_speed) / (0.5 * min_speed), 0.0), 1.0)


class FuzzyDyc:
    """Seed 001: fuzzy PD control of the yaw-rate error -> yaw moment (a chassis demand)."""

    Options = FuzzyDycOptions
    INPUTS = (Input("vx", "m/s", "CG forward speed estimate"),
              Input("mu", "-", "road friction estimate (only with friction_bound)", per_wheel=True,
                    optional=True))
    SIGNALS = (Signal("yaw_rate_ref", "rad/s", "eq 12 reference yaw rate r_d"),
               Signal("error", "rad/s", "e = r - r_d"),
               Signal("error_rate", "rad/s^2", "filtered de/dt"))
    # the yaw moment is the output's own channel, ctrl.<id>.mz (with fx, steer_front, ...)
    ACCEPTS = (DriverDemand,)
    PRODUCES = ChassisDemand

    def __init__(self, options: FuzzyDycOptions = FuzzyDycOptions()):
        self.options, self.rate_hz = options, options.rate_hz
        self._design = dyc_design(options.output_levels)
        if options.inference == "surface":
            self._surface = RuleSurface(self._design).scalar
        else:
            fs = simpful_system(self._design)
            self._surface = lambda x, y: infer(fs, self._design, x, y)

    def reset(self, ctx: PluginContext) -> None:
        v = ctx.vehicle
        self._reference = YawReference.from_bicycle(BicycleModel.from_calibration(ctx.calibration))
        self._cal = ctx.calibration
        self._radius, self._ratio = v.wheel.rolling_radius, v.steering.ratio
        self._error_rate = FilteredDerivative(self.options.error_rate_time_constant, ctx.period)

    def update(self, t, sensors, inputs, upstream: DriverDemand, demand):
        o = self.options
        vx = inputs["vx"]
        mu = float(np.mean(self._cal.friction(inputs.get("mu")))) if o.friction_bound else None
        # eq 12 from the measured steering-wheel angle (the seed's sensor set)
        r_d = reference_yaw_rate(self._reference, sensors.steering_wheel_angle / self._ratio, vx, mu)
        e = sensors.yaw_rate - r_d
        if not math.isfinite(e):           # no speed estimate yet: no moment
            e, r_d = 0.0, math.nan
        de = self._error_rate(e)
        u = self._surface(e / o.error_scale, de / o.error_rate_scale)
        mz = o.mz_max * u * speed_fade(vx, o.min_speed) if math.isfinite(vx) else 0.0
        out = ChassisDemand(fx=upstream.torque / self._radius, mz=mz,
                            steer_front=upstream.steering_wheel_angle / self._ratio,
                            brake_pressure=upstream.brake_pressure)
        return out, {"yaw_rate_ref": r_d, "error": e, "error_rate": de}
