"""Open-loop input profiles (steering, torque, brake) as pure functions of time."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehsim.config import param
from vehsim.errors import ConfigError
from vehsim.manoeuvres import fmvss126


@dataclass(frozen=True, kw_only=True)
class Profile:
    """u(t) = offset + shape(t - start). The amplitude's unit is the channel's (see the driver).

    kind: constant (offset + amplitude from t = 0), step (to amplitude from ``start``, with a
    linear rise over ``rise_time``), ramp (slope ``rate`` per second from ``start``, capped at
    ``amplitude`` in magnitude when amplitude != 0), sine (amplitude sin(2 pi f (t - start))
    for ``cycles`` periods, 0 = endless), sine_dwell (FMVSS 126 S7.9.1 sine with dwell of
    ``amplitude`` from ``start``: 0.7 Hz unless ``frequency`` is set, ``dwell`` s at the second
    peak, ``direction`` +1 first half-cycle positive (left), -1 mirrored;
    :func:`vehsim.manoeuvres.fmvss126.sine_with_dwell`).
    ``frequency`` unset means 0.5 Hz for sine, 0.7 Hz for sine_dwell.
    """

    kind: str = param("constant", choices=("constant", "step", "ramp", "sine", "sine_dwell"))
    amplitude: float = param(0.0)
    offset: float = param(0.0)
    start: float = param(0.0, unit="s", lo=0.0)
    rise_time: float = param(0.0, unit="s", lo=0.0)
    rate: float = param(0.0, unit="1/s")
    frequency: float | None = param(None, unit="Hz", lo=0.0, lo_open=True)
    cycles: float = param(1.0, lo=0.0)
    dwell: float = param(fmvss126.DWELL, unit="s", lo=0.0, hi=10.0, doc="sine_dwell: dwell time")
    direction: int = param(1, lo=-1, hi=1, doc="sine_dwell: +1 or -1")

    def validate(self, source, prefix):
        if self.direction not in (1, -1):
            raise ConfigError(source, f"{prefix}.direction" if prefix else "direction",
                              self.direction, "must be +1 or -1")


def profile_value(p: Profile, t: float) -> float:
    """The profile's value at time ``t`` [s]."""
    tau = t - p.start
    if p.kind == "constant":
        return p.offset + p.amplitude
    if tau <= 0.0:
        return p.offset
    if p.kind == "step":
        frac = 1.0 if p.rise_time <= 0.0 else min(tau / p.rise_time, 1.0)
        return p.offset + p.amplitude * frac
    if p.kind == "ramp":
        u = p.rate * tau
        if p.amplitude != 0.0:
            u = max(min(u, abs(p.amplitude)), -abs(p.amplitude))
        return p.offset + u
    if p.kind == "sine_dwell":
        f = fmvss126.FREQUENCY if p.frequency is None else p.frequency
        return p.offset + float(fmvss126.sine_with_dwell(tau, p.amplitude, direction=p.direction,
                                                         frequency=f, dwell=p.dwell))
    # sine
    f = 0.5 if p.frequency is None else p.frequency
    if p.cycles > 0.0 and tau * f >= p.cycles:
        return p.offset
    return p.offset + p.amplitude * math.sin(2.0 * math.pi * f * tau)
