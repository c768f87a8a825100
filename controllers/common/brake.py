"""The ECU's model of its friction brakes: the wheel pressures it expects from the commands it
sent, the first-order lag of the calibration's brake time constant (what production units
estimate by a hydraulic model instead of reading a 100 Hz pressure sensor). Shared by the ABS
controllers (traction/slip_control.py, traction/threshold_abs.py)."""

from __future__ import annotations

from controllers.common.motor import lag_factor


class BrakeLagModel:
    """Expected wheel pressures ``pressure`` [bar] (4,) following the ``command`` [bar] (4,)
    sent at the previous update through p <- p + a (c - p), a = 1 - exp(-T / tau_b)."""

    def __init__(self, cal, period: float):
        self.gain = 1.0 - lag_factor(cal.vehicle.brake.time_constant, period)
        self.pressure = [0.0] * 4
        self.command = [0.0] * 4

    def advance(self) -> list:
        """One period of the lag towards the last commands; the expected pressures."""
        a = self.gain
        self.pressure = [p + a * (c - p) for p, c in zip(self.pressure, self.command)]
        return self.pressure

    def command_to_reach(self, i: int, target: float) -> float:
        """The command [bar] that brings wheel i's expected pressure to ``target`` [bar] in
        one period (the lag inverted; unclipped)."""
        p = self.pressure[i]
        return p + (target - p) / self.gain
