r"""The classic rule-based ABS: wheel-deceleration and slip thresholds, valve-like pressure steps.

The baseline every ABS is measured against: the Bosch control cycle (Bosch Automotive Handbook,
"Antilock braking system", the braking-control cycle and its low-friction variant; Burckhardt,
Fahrwerktechnik: Radschlupf-Regelsysteme, 1993), per wheel, on the wheel's rim acceleration a
and its slip lambda = (v_ref - r omega) / v_ref against a reference speed v_ref::

    phase 1  build      the driver's pressure; the wheel decelerates. a < -a_d          -> 2
    phase 2  hold       pressure held (the slip may still be stable). lambda > lambda_1 -> 3;
                        a > -a_d again (a transient of the pressure rise)            -> 1
    phase 3  dump       until a > -a_d                                               -> 4
    phase 4  hold       the wheel re-accelerates. a > +A -> 5; a rose above +a and fell
                        back below it -> 7; a < -a_d -> 8. No +a within ``hold_time``:
                        slip below lambda_1 (it rolls stably) -> 7; else (low mu: it does
                        not recover) -> 3 again, a further dump until a > +a (the stepped
                        dump of the low-mu cycle)
    phase 5  build      at the build rate while a > +A (the wheel has far more grip than
                        the pressure uses), then                                     -> 6
    phase 6  hold       until a < +a                                                 -> 7
    phase 7  stepped    pulses: ``step_build_time`` at the build rate, ``step_hold_time``
             build      held (a slow mean rise that probes the peak) until a < -a_d  -> 8;
                        the pressure reaches the driver's: ABS off                   -> 1
    phase 8  dump       as 3, without waiting for the slip threshold (from the second cycle
                        on, the deceleration alone triggers the dump)                -> 4

Phase 0: no brake demand, or v_ref below ``min_speed`` (2 m/s), where ABS units switch off
and the driver's pressure passes.

Valves. Production ABS has no wheel-pressure sensors: the ECU estimates the wheel pressure
p_hat as the first-order lag (the calibration's brake time constant) of the commands it sent,
and each cycle commands what moves p_hat as the valve would: hold (p_hat), build or dump at
``build_rate`` / ``dump_rate`` (the one-period inverse of the lag, clipped to [0, driver's
pressure]: a dump then falls as fast as the brake's own lag allows, the 55-130 ms of a
hydraulic ABS the seed 002 text after eq 2.15 quotes). The command never exceeds the driver's.

Thresholds (designed here; of the Bosch / Burckhardt kind, not taken from a table). a is the
filtered rim acceleration r omega_dot minus the car's measured acceleration a_x (``relative``,
default; ``False``: r omega_dot, the textbook's absolute form): a wheel rolling with the car
reads 0 on any road, so one set of thresholds serves dry asphalt (where the car itself
decelerates at 1.1 g, within 6 m/s^2 of an absolute -a_d of 1.6 g, and every 5 bar pulse of the
stepped build crossed it: measured, 45.0 m instead of 39.3 m on the full car) and snow.
-a_d = -16 m/s^2 (slip growing by 16 / V per second: 0.6 /s at 100 km/h; 5 sigma of this
module's acceleration estimate on a 16384-count encoder, 3 m/s^2 measured while coasting);
+a = 10 m/s^2; +A = 40 m/s^2 (4 +a: a released wheel re-accelerates at up to 45-60 m/s^2
against the car through this car's 50 ms brake lag, on snow and on dry, so phase 5 is reached
in the cycles with the deepest release; the textbook's 10 +a presumes a faster release); lambda_1 = 0.1 (the start of the ECU tyre's
peak-slip range on dry, 0.10-0.15 over the loads: a wheel held at -a_d and still slipping more
is at or past its peak; on low mu the peak is lower, 0.035, and the classic cycle runs past it:
the measured price of a fixed threshold); build 1000 bar/s, dump 2000 bar/s (inlet and outlet
valve gradients of the 10^3 bar/s order, the dump faster: the outlet valve opens to the
low-pressure accumulator); stepped build 5 ms on, 15 ms held (a mean of 250 bar/s); hold_time
20 ms (four cycles).

Signals: the rim acceleration from the measured wheel speed through s / (tau s + 1)
(``accel_filter_time`` 10 ms; :class:`controllers.common.filters.FilteredDerivative`), computed
at this module's own rate (the sensor frame's ``wheel_accel`` is a 1 ms difference of a
quantised speed: hundreds of m/s^2 of noise with a 16384-count encoder). Reference speed
(``reference``): ``wheels`` (default), the classic one from the wheel speeds alone: the fastest
wheel's circumferential speed, falling no faster than the measured deceleration (pitch-
compensated accelerometer) plus ``reference_margin`` (0.5 m/s^2: the accelerometer's bias and
the error of the quasi-static pitch compensation, ~4 % of 10 m/s^2; the slope must err
downwards, as a reference above the car is never corrected by the wheels), so it bridges the
cycles in which every wheel slips; ``input``: a bound speed estimate ``vx``. Default ``wheels``
because it does not depend on a speed estimator staying right while all four wheels slip (the
Kalman estimate of this project drifts low under four-wheel ABS: tests/test_slip_control.py).

Regeneration: production cars blend regenerative braking out on the wheels where ABS acts (the
friction brake alone modulates), so the motor torque of a wheel in phases 2-8 is zero;
elsewhere the upstream torque passes. Rate: 200 Hz by default (classic units cycle every 5-10
ms), up to 1 kHz (measured on the reference model: 6.3 % and 15.0 % over the ideal at 1 kHz,
7.2 % and 15.5 % at 200 Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.brake import BrakeLagModel
from controllers.common.filters import FilteredDerivative
from controllers.common.planar import longitudinal_acceleration, pitch_gradient
from controllers.passthrough import CommandFromDriver
from vehsim.ecu_api import (
    ActuatorCommand,
    ConfigError,
    DriverDemand,
    Input,
    PluginContext,
    RateOptions,
    Signal,
    param,
)

OFF, BUILD, HOLD, DUMP, HOLD_RECOVER, BUILD_FAST, HOLD_HIGH, STEP_BUILD, DUMP_AGAIN = range(9)


@dataclass(frozen=True, kw_only=True)
class ThresholdAbsOptions(RateOptions):
    rate_hz: float = param(200.0, unit="Hz", lo=10.0, hi=1000.0,
                           doc="control cycle (classic units: 100-200 Hz); at most 1 kHz")
    decel_threshold: float = param(16.0, unit="m/s^2", lo=1.0, hi=200.0, doc="-a: rim deceleration that holds")
    accel_threshold: float = param(10.0, unit="m/s^2", lo=0.5, hi=200.0, doc="+a: re-acceleration that holds")
    high_accel_threshold: float = param(40.0, unit="m/s^2", lo=1.0, hi=2000.0,
                                        doc="+A: re-acceleration that builds")
    slip_threshold: float = param(0.1, unit="-", lo=0.01, hi=0.9, doc="lambda_1: slip that dumps")
    build_rate: float = param(1000.0, unit="bar/s", lo=1.0, hi=1e5, doc="inlet valve open")
    dump_rate: float = param(2000.0, unit="bar/s", lo=1.0, hi=1e5, doc="outlet valve open")
    step_build_time: float = param(0.005, unit="s", lo=0.0, hi=1.0, doc="stepped build: pulse at the build rate")
    step_hold_time: float = param(0.015, unit="s", lo=0.0, hi=1.0, doc="stepped build: hold between pulses")
    hold_time: float = param(0.02, unit="s", lo=0.0, hi=1.0,
                             doc="phase 4 hold without re-acceleration: then dump again (slip still "
                                 "above lambda_1, low mu) or stepped build (slip below)")
    accel_filter_time: float = param(0.01, unit="s", lo=0.0, hi=0.5, doc="tau of the rim acceleration")
    relative: bool = param(True, doc="thresholds on r omega_dot - a_x (the wheel against the car's measured "
                                     "acceleration), else on r omega_dot (the textbook's absolute form)")
    reference: str = param("wheels", choices=("wheels", "input"),
                           doc="reference speed: from the wheel speeds, or the bound vx estimate")
    reference_margin: float = param(0.5, unit="m/s^2", lo=0.0, hi=20.0,
                                    doc="the wheel reference falls at most |ax| + this")
    min_speed: float = param(2.0, unit="m/s", lo=0.0, hi=30.0, doc="below this reference ABS is off")

    def validate(self, source, prefix):
        if self.high_accel_threshold <= self.accel_threshold:
            raise ConfigError(source, f"{prefix}.high_accel_threshold", self.high_accel_threshold,
                              f"must exceed accel_threshold ({self.accel_threshold})")
        if self.step_build_time + self.step_hold_time <= 0.0:
            raise ConfigError(source, f"{prefix}.step_hold_time", self.step_hold_time,
                              "step_build_time + step_hold_time must be > 0")


class ThresholdAbs:
    """Bosch-style threshold ABS per wheel (module notes): phases 1-8, valve-rate pressure steps."""

    Options = ThresholdAbsOptions
    INPUTS = (Input("vx", "m/s", "vehicle speed estimate (reference = input)", optional=True),)
    SIGNALS = (Signal("phase", "-", "control phase (0 off, 1 build ... 8 dump; module notes)", per_wheel=True),
               Signal("pressure_command", "bar", "wheel pressure commanded", per_wheel=True),
               Signal("slip", "-", "(v_ref - r omega) / v_ref", per_wheel=True),
               Signal("rim_accel", "m/s^2", "filtered r omega_dot (minus a_x when relative)", per_wheel=True),
               Signal("reference_speed", "m/s", "v_ref"))
    ACCEPTS = (ActuatorCommand, DriverDemand)     # a DriverDemand: the pass-through's command
    PRODUCES = ActuatorCommand

    def __init__(self, options: ThresholdAbsOptions = ThresholdAbsOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        self._as_command = CommandFromDriver(ctx)
        o, cal = self.options, ctx.calibration
        self._period = T = ctx.period
        self._radius = np.asarray(cal.tyre.rolling_radius, float).tolist()
        self._brake = BrakeLagModel(cal, T)   # p_hat: the wheel pressure expected from the commands sent
        self._pitch = pitch_gradient(cal)
        self._n_on = max(int(round(o.step_build_time / T)), 1)
        self._n_off = max(int(round(o.step_hold_time / T)), 0)
        self._accel = [FilteredDerivative(o.accel_filter_time, T) for _ in range(4)]
        self._phase = [OFF] * 4
        self._timer = [0.0] * 4          # s in the current phase (stepped build / low-mu hold)
        self._above_a = [False] * 4      # phase 4: the wheel has re-accelerated beyond +a
        self._deep = [False] * 4         # a further (low-mu) dump from phase 4
        self._v_ref = math.nan
        self._ax = 0.0                   # measured longitudinal acceleration [m/s^2]

    def _reference(self, sensors, inputs, rim: list) -> float:
        """v_ref [m/s] (module notes)."""
        o = self.options
        if o.reference == "input":
            return float(inputs["vx"])
        fastest = max(rim)
        if not math.isfinite(self._v_ref):
            return fastest
        fall = (max(-self._ax, 0.0) + o.reference_margin) * self._period
        return max(fastest, self._v_ref - fall)

    def _step(self, i: int, a: float, lam: float) -> str:
        """Advance wheel i's phase one cycle; returns the valve action ("build", "hold", "dump",
        "driver": the driver's pressure)."""
        o, T = self.options, self._period
        ph = self._phase[i]
        self._timer[i] += T
        timer, new = self._timer[i], ph
        if ph in (OFF, BUILD):
            new = HOLD if a < -o.decel_threshold else BUILD
        elif ph == HOLD:                 # first cycle: past the peak (dump) or a transient (build on)
            new = DUMP if lam > o.slip_threshold else (BUILD if a > -o.decel_threshold else HOLD)
        elif ph in (DUMP, DUMP_AGAIN):
            # the first dumps end when the wheel stops decelerating; a further (low-mu) dump
            # when it re-accelerates beyond +a (or nothing is left to dump)
            done = (a > o.accel_threshold or self._brake.pressure[i] < 1.0) if self._deep[i] else a > -o.decel_threshold
            if done:
                new, self._above_a[i], self._deep[i] = HOLD_RECOVER, False, False
        elif ph == HOLD_RECOVER:
            if a < -o.decel_threshold:
                new = DUMP_AGAIN
            elif a > o.high_accel_threshold:
                new = BUILD_FAST
            elif a > o.accel_threshold:
                self._above_a[i] = True
            elif self._above_a[i] or (timer >= o.hold_time and lam < o.slip_threshold):
                new = STEP_BUILD             # recovered, or rolling stably
            elif timer >= o.hold_time:       # not recovering (low mu): dump until it re-accelerates
                new, self._deep[i] = DUMP, True
        elif ph == BUILD_FAST:
            if a < o.high_accel_threshold:
                new = HOLD_HIGH
        elif ph == HOLD_HIGH:
            if a < o.accel_threshold:
                new = STEP_BUILD
        elif ph == STEP_BUILD:
            if a < -o.decel_threshold:
                new = DUMP_AGAIN
        if new != ph:
            self._timer[i] = 0.0
        self._phase[i] = new
        if new in (OFF, BUILD):
            return "driver"
        if new in (DUMP, DUMP_AGAIN):
            return "dump"
        if new == BUILD_FAST:
            return "build"
        if new == STEP_BUILD:       # whole cycles: a pulse of n_on cycles every n_on + n_off
            n = int(round(self._timer[i] / T)) - 1
            return "build" if n % (self._n_on + self._n_off) < self._n_on else "hold"
        return "hold"

    def _valve(self, i: int, action: str, p_driver: float) -> float:
        """The pressure command [bar] that moves the wheel pressure (the lag model p_hat) as the
        valve action does in one period: hold p_hat, or change it at the build / dump rate
        (as fast as the brake's lag allows), never above the driver's pressure."""
        o, p = self.options, self._brake.pressure[i]
        if action == "driver":
            return p_driver
        if action == "hold":
            return min(p, p_driver)
        rate = o.build_rate if action == "build" else -o.dump_rate
        target = min(max(p + rate * self._period, 0.0), p_driver)
        cmd = min(max(self._brake.command_to_reach(i, target), 0.0), p_driver)
        if action == "build" and cmd >= p_driver and self._phase[i] == STEP_BUILD:
            self._phase[i], self._timer[i] = BUILD, 0.0      # the driver's pressure fits again: ABS off
        return cmd

    def update(self, t, sensors, inputs, upstream: ActuatorCommand, demand):
        upstream = self._as_command(upstream)
        o = self.options
        self._brake.advance()
        omega = sensors.wheel_speed.tolist()
        rim = [w * r for w, r in zip(omega, self._radius)]
        self._ax = longitudinal_acceleration(sensors.ax, self._pitch)
        car = self._ax if o.relative else 0.0
        accel = [f(v) - car for f, v in zip(self._accel, rim)]
        self._v_ref = v_ref = self._reference(sensors, inputs, rim)
        p_up = [max(p, 0.0) for p in upstream.brake_pressure.tolist()]
        torque = upstream.torque.copy()
        slip, cmd = [0.0] * 4, [0.0] * 4
        for i in range(4):
            slip[i] = lam = (v_ref - rim[i]) / max(v_ref, 0.1) if math.isfinite(v_ref) else 0.0
            if p_up[i] <= 0.0 or not (v_ref >= o.min_speed):
                self._phase[i], self._timer[i], self._deep[i] = OFF, 0.0, False
                cmd[i] = p_up[i]
            else:
                cmd[i] = self._valve(i, self._step(i, accel[i], lam), p_up[i])
            if self._phase[i] > BUILD:
                torque[i] = 0.0                  # regeneration blended out where ABS acts
        self._brake.command = cmd
        out = ActuatorCommand(torque=torque, brake_pressure=np.array(cmd),
                              steer_front=upstream.steer_front, steer_rear=upstream.steer_rear)
        return out, {"phase": np.array(self._phase, float), "pressure_command": out.brake_pressure,
                     "slip": np.array(slip), "rim_accel": np.array(accel), "reference_speed": v_ref}
