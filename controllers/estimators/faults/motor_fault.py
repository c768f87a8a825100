"""Motor fault factors from commanded against reported torque (seed 003's eta_i, estimated).

Seed 003 (eqs 23-27) allocates with each motor's fault factor eta_i in [0, 1] (1 healthy, 0
lost). The ECU does not read the scenario's fault schedule (DESIGN rule 4): it compares what
it asked of each motor with what the drive reports. Per wheel, at each update:

    x_k   = a x_(k-1) + (1 - a) sat(T_cmd,(k-1))           the torque a healthy motor delivers at the
                                                           period's end: the ECU's envelope and lag
                                                           (a = exp(-T_a / tau), T_a = T - command delay)
    e_k   = a_r x_(k-1) + (1 - a_r) sat(T_cmd,(k-1))       what its report shows: the torque the report
                                                           measured, ``report_delay`` earlier
                                                           (a_r = exp(-(T_a - report delay) / tau))
    S_ee  = l S_ee + e_k^2,   S_em = l S_em + e_k m_k      recursive least squares of m = eta e,
    eta^  = S_em / S_ee  (while S_ee > the excitation floor) forgetting l = exp(-T / tau_f)

m_k the reported torque. The delays are the drive interface's data-sheet figures (a CAN
command takes about 1 ms to act, the torque report is about 5 ms old): without them a
command that changes every period (a sliding-mode controller's) reads as a motor that
delivers 85 % of it (measured on seed 003's no-fault case). Where the motor is asked for (almost) nothing the estimate holds:
eta is not observable at zero torque. A wheel whose estimate falls below ``threshold`` is
flagged as faulty (latched, as the fault schedules are permanent) and the time recorded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.common.motor import MotorModel, lag_factor, torque_envelope
from vehsim.ecu_api import PluginContext, RateOptions, Signal, param


@dataclass(frozen=True, kw_only=True)
class MotorFaultOptions(RateOptions):
    forgetting_time: float = param(0.1, unit="s", lo=0.001, hi=10.0,
                                   doc="time constant of the least squares' forgetting (the estimate's memory)")
    min_torque: float = param(20.0, unit="N m", lo=0.0, hi=1e4,
                              doc="excitation floor: the estimate moves only while the expected torque's RMS "
                                  "over the memory exceeds this")
    threshold: float = param(0.9, lo=0.0, hi=1.0, doc="a wheel whose estimate falls below this is flagged faulty")
    command_delay: float = param(0.001, unit="s", lo=0.0, hi=0.1,
                                 doc="from the command's computation to the motor acting on it (drive interface)")
    report_delay: float = param(0.005, unit="s", lo=0.0, hi=0.1,
                                doc="age of the drive's torque report when the ECU reads it (drive interface)")


class MotorFaultEstimator:
    """Per-wheel motor fault factor eta^ from commanded vs reported torque (module docstring)."""

    Options = MotorFaultOptions
    INPUTS = ()
    OUTPUTS = (Signal("eta", "-", "estimated fault factor of each motor (1 healthy, 0 lost)", per_wheel=True),
               Signal("faulty", "-", "1 once the estimate fell below the threshold (latched)", per_wheel=True))
    SIGNALS = (Signal("expected_torque", "N m", "the torque a healthy motor would deliver", per_wheel=True),
               Signal("detection_time", "s", "when the first motor was flagged (NaN: none)"))

    def __init__(self, options: MotorFaultOptions = MotorFaultOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        o = self.options
        self._motor = MotorModel.from_calibration(ctx.calibration)
        self._driven = ctx.vehicle.motor.wheel_mask.astype(bool)
        acting = max(ctx.period - o.command_delay, 0.0)
        self._a = lag_factor(self._motor.time_constant, acting)
        self._a_report = lag_factor(self._motor.time_constant, max(acting - o.report_delay, 0.0))
        self._forget = math.exp(-ctx.period / o.forgetting_time)
        # S_ee of a steady expected torque T is T^2 / (1 - l): the floor in the same units
        self._floor = o.min_torque ** 2 / (1.0 - self._forget)
        self._expected = np.zeros(4)
        self._see, self._sem = np.zeros(4), np.zeros(4)
        self._eta, self._faulty = np.ones(4), np.zeros(4)
        self._detected = math.nan

    def update(self, t, sensors, inputs, last_command):
        command = np.array([torque_envelope(float(c), float(w), self._motor)
                            for c, w in zip(last_command.torque, sensors.wheel_speed)])
        e = self._a_report * self._expected + (1.0 - self._a_report) * command
        self._expected = self._a * self._expected + (1.0 - self._a) * command
        m = sensors.motor_torque
        self._see = self._forget * self._see + e * e
        self._sem = self._forget * self._sem + e * m
        excited = self._driven & (self._see > self._floor)
        self._eta[excited] = np.clip(self._sem[excited] / self._see[excited], 0.0, 1.2)
        newly = excited & (self._eta < self.options.threshold) & (self._faulty == 0.0)
        if np.any(newly) and math.isnan(self._detected):
            self._detected = float(t)
        self._faulty[newly] = 1.0
        return {"eta": self._eta.copy(), "faulty": self._faulty.copy(), "expected_torque": e.copy(),
                "detection_time": self._detected}


class MotorFaultOracle:
    """The fault factors the ECU was told (``[ecu] oracle_faults = true``: the scenario's
    schedule as calibration), with the same outputs as :class:`MotorFaultEstimator`: an
    allocation run on it separates the estimator's delay and error from the allocation's."""

    Options = RateOptions
    INPUTS = ()
    OUTPUTS = MotorFaultEstimator.OUTPUTS
    SIGNALS = ()

    def __init__(self, options: RateOptions = RateOptions()):
        self.options, self.rate_hz = options, options.rate_hz

    def reset(self, ctx: PluginContext) -> None:
        self._calibration = ctx.calibration
        if "motor_faults" not in ctx.calibration.sources:      # not told (an empty schedule is a told one)
            import warnings
            warnings.warn("motor_fault_oracle: the ECU was told no fault schedule ([ecu] oracle_faults = "
                          "true tells it the scenario's): every factor stays 1", stacklevel=2)

    def update(self, t, sensors, inputs, last_command):
        eta = self._calibration.fault_factors(t)
        return {"eta": eta, "faulty": (eta < 1.0).astype(float)}
