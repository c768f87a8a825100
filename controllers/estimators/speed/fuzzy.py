r"""Seed 001's fuzzy-weighted vehicle-speed estimator (SAE 2002-01-1588, "Speed estimator",
figure 10): wheel speeds and the integrated acceleration, weighted by fuzzy rules, averaged.

Stage 1, preprocessing (each update, period T):

    v_i     = the CG speed wheel i implies (measured wheel speed x radius, yaw and steer
              kinematics removed: ``measurements.cg_speeds``)
    lambda_i = (v_i - v_hat) / max(|v_hat|, v_floor)       slip against the previous estimate
    a_m     = accelerometer, pitch-compensated (``measurements.body_acceleration``)
    o      += (T / tau_o) (a_m - (v_hat - v_hat_prev) / T - o)   offset: "subtracting the
              derivation of the estimated speed from the measured acceleration and then
              low-pass filtering"
    a_c     = a_m - o,     v_int = v_hat + a_c T              the integrated acceleration

Stage 2, fuzzy weights and the weighted average::

    w_i = W_wheel(|lambda_i|, |a_c|),   w_a = W_int(|a_c|, min_i |lambda_i|)
    v_hat = (sum_i w_i v_i + w_a v_int) / (sum_i w_i + w_a)

The seed's membership functions (its figure 11) and rule tables (table 3) did not survive
extraction; they are designed here from the two rules the text states ("in cruise driving,
the integral of the vehicle acceleration is not reliable"; "in braking situation all wheel
speeds are weighted low, because of large wheel slips"):

* inputs are Ruspini partitions (``controllers.common.fuzzy``): |lambda| Small / Medium /
  Large over breakpoints (0.01, 0.025, 0.05); |a_c| Cruise / Moderate / Hard over
  (0.5, 1.5, 3.5) m/s^2 (the same partition in both systems);
* wheel weight (zero-order Sugeno, crisp outputs Zero 0, Low 0.05, Medium 0.3, High 1)::

      |slip| \ |a|   Cruise   Moderate   Hard
      Small          High     Medium     Low
      Medium         Medium   Low        Low
      Large          Zero     Zero       Zero
* integration weight (LowInt 1, HighInt 20, VeryHighInt 1000)::

      |a| \ min |slip|   Small        Medium       Large
      Cruise             LowInt       HighInt      VeryHighInt
      Moderate           HighInt      HighInt      VeryHighInt
      Hard               VeryHighInt  VeryHighInt  VeryHighInt

  (cruise and every wheel rolling: the wheels; hard acceleration or every wheel slipping:
  the integral; the product AND blends neighbouring cells.)

A limit of this rule base (the slip is measured against the previous estimate): once the
estimate has drifted far enough from every wheel, every wheel reads as slipping and the
estimate integrates on. Letting "slipping" wheels back in at low acceleration cures that but
lets a spinning wheel pull the estimate in a launch on snow (measured: launch RMS 0.032 ->
0.056 m/s), so the estimator only resets to the wheels at a standstill (every wheel below
``standstill_speed`` and |a| below 0.3 m/s^2), as production estimators do.

The weights' scales matter because the average acts every update: the wheels' share
alpha = sum w_i / (sum w_i + w_a) per update of T is a first-order pull towards the wheels
with time constant T (1 - alpha) / alpha: 2.5 ms in cruise (the wheels), 0.4 s in moderate
acceleration, 50 s and more in hard braking or with every wheel slipping (the integral).

Two choices beyond the seed, each an option: the slip denominator is floored at ``v_floor``
(1 m/s: at a standstill the wheel-speed noise must not read as slip), and the accelerometer
is pitch-compensated (a 0.4 g launch pitches this car's nose up by 1.1 deg, which reads as
0.19 m/s^2 of extra acceleration). Inference: simpful, tabulated as a rule surface at reset
(``inference = "surface"``, a few us per update) or called live (``"simpful"``, about 2 ms
per update on CI: five inferences).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.fuzzy import Partition, RuleSurface, SugenoDesign, infer, simpful_system
from controllers.estimators.speed.measurements import WheelModel, body_acceleration, cg_speeds
from vehsim.ecu_api import ConfigError, PluginContext, RateOptions, Signal, param

# Table 3 as designed here (the seed's did not survive extraction). Rows: the first input's
# terms, columns: the second's.
WHEEL_TABLE = (              # slip \ acceleration:  Cruise    Moderate   Hard
    ("High", "Medium", "Low"),                      # Small
    ("Medium", "Low", "Low"),                       # Medium
    ("Zero", "Zero", "Zero"),                       # Large
)
INTEGRAL_TABLE = (           # acceleration \ min slip: Small   Medium      Large
    ("LowInt", "HighInt", "VeryHighInt"),           # Cruise
    ("HighInt", "HighInt", "VeryHighInt"),          # Moderate
    ("VeryHighInt", "VeryHighInt", "VeryHighInt"),  # Hard
)


@dataclass(frozen=True, kw_only=True)
class FuzzySpeedOptions(RateOptions):
    slip_breakpoints: tuple[float, float, float] = param(
        (0.01, 0.025, 0.05), unit="-", lo=0.0, hi=0.9,
        doc="|slip| partition Small / Medium / Large: p1 < p2 < p3")
    accel_breakpoints: tuple[float, float, float] = param(
        (0.5, 1.5, 3.5), unit="m/s^2", lo=0.0, hi=50.0,
        doc="|acceleration| partition Cruise / Moderate / Hard: p1 < p2 < p3")
    wheel_weights: tuple[float, float, float, float] = param(
        (0.0, 0.05, 0.3, 1.0), lo=0.0, hi=1e6, doc="wheel weight outputs Zero, Low, Medium, High")
    integral_weights: tuple[float, float, float] = param(
        (1.0, 20.0, 1000.0), lo=0.0, hi=1e9, doc="integration weight outputs Low, High, VeryHigh")
    offset_time_constant: float = param(2.0, unit="s", lo=0.01, hi=1000.0,
                                        doc="low-pass of the accelerometer offset (tau_o)")
    v_floor: float = param(1.0, unit="m/s", lo=0.01, hi=10.0, doc="smallest slip denominator")
    standstill_speed: float = param(0.05, unit="m/s", lo=0.0, hi=1.0,
                                    doc="every wheel slower (and |a| < 0.3 m/s^2): the car stands")
    pitch_compensation: bool = param(True, doc="remove the body pitch's gravity component from ax")
    inference: str = param("surface", choices=("surface", "simpful"),
                           doc="tabulated rule surface, or simpful called every update")

    def validate(self, source, prefix):
        for name in ("slip_breakpoints", "accel_breakpoints"):
            p = getattr(self, name)
            if not p[0] < p[1] < p[2]:
                raise ConfigError(source, f"{prefix}.{name}", list(p), "must increase: p1 < p2 < p3")


def designs(o: FuzzySpeedOptions) -> tuple[SugenoDesign, SugenoDesign]:
    """The wheel-weight and integration-weight systems of options ``o``."""
    slip = Partition("SLIP", ("Small", "Medium", "Large"), o.slip_breakpoints, 1.0)
    slip_min = Partition("SLIPMIN", ("Small", "Medium", "Large"), o.slip_breakpoints, 1.0)
    acc = Partition("ACC", ("Cruise", "Moderate", "Hard"), o.accel_breakpoints, 100.0)
    wheel = SugenoDesign((slip, acc), "W", tuple(zip(("Zero", "Low", "Medium", "High"), o.wheel_weights)),
                         WHEEL_TABLE)
    integral = SugenoDesign((acc, slip_min), "WINT",
                            tuple(zip(("LowInt", "HighInt", "VeryHighInt"), o.integral_weights)),
                            INTEGRAL_TABLE)
    return wheel, integral


class FuzzySpeed:
    """Seed 001: fuzzy-weighted average of the wheel speeds and the integrated acceleration."""

    Options = FuzzySpeedOptions
    INPUTS = ()
    OUTPUTS = (Signal("vx", "m/s", "CG forward speed"),)
    SIGNALS = (Signal("w_wheel", "-", "fuzzy weight of each wheel's speed", per_wheel=True),
               Signal("w_integral", "-", "fuzzy weight of the integrated acceleration"),
               Signal("slip", "-", "each wheel's slip against the previous estimate", per_wheel=True),
               Signal("accel", "m/s^2", "corrected longitudinal acceleration a_c"),
               Signal("offset", "m/s^2", "accelerometer offset o"))

    def __init__(self, options: FuzzySpeedOptions = FuzzySpeedOptions()):
        self.options, self.rate_hz = options, options.rate_hz
        self._wheel_design, self._integral_design = designs(options)
        if options.inference == "surface":
            self._wheel_weight = RuleSurface(self._wheel_design)
            self._integral_weight = RuleSurface(self._integral_design)
        else:
            self._wheel_weight = self._live(self._wheel_design)
            self._integral_weight = self._live(self._integral_design)

    @staticmethod
    def _live(design: SugenoDesign):
        fs = simpful_system(design)
        return lambda x, y: np.vectorize(lambda a: infer(fs, design, a, y))(x)

    def reset(self, ctx: PluginContext) -> None:
        self._model = WheelModel.from_calibration(ctx.calibration)
        self._period = ctx.period
        self._v = math.nan           # the estimate (NaN: not started)
        self._offset = 0.0

    def update(self, t, sensors, inputs, last_command):
        o, T = self.options, self._period
        v_i = cg_speeds(sensors, self._model)
        a_m = body_acceleration(sensors, self._model, o.pitch_compensation)
        if math.isnan(self._v):      # first update: the wheels are all there is
            self._v = self._v_prev = float(np.median(v_i))
        slip = (v_i - self._v) / max(abs(self._v), o.v_floor)
        dv = (self._v - self._v_prev) / T
        self._offset += min(T / o.offset_time_constant, 1.0) * (a_m - dv - self._offset)
        a_c = a_m - self._offset
        v_int = self._v + a_c * T
        w = self._wheel_weight(np.abs(slip), abs(a_c))
        w_int = float(self._integral_weight(abs(a_c), float(np.min(np.abs(slip)))))
        total = float(np.sum(w)) + w_int
        v_new = (float(np.dot(w, v_i)) + w_int * v_int) / total if total > 0.0 else v_int
        self._v_prev, self._v = self._v, v_new
        if float(np.max(np.abs(v_i))) < o.standstill_speed and abs(a_m - self._offset) < 0.3:
            self._v = self._v_prev = v_new = float(np.mean(v_i))   # standing: the wheels are right
        return {"vx": v_new, "w_wheel": w, "w_integral": w_int, "slip": slip, "accel": a_c,
                "offset": self._offset}
