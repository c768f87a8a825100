"""Open-loop input profiles (steering, torque, brake) as pure functions of time."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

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
    random: a band-limited random signal, the multisine of :func:`random_value`: the harmonics
    k f0, k = 1 .. 16, of f0 = ``frequency`` / 16 (1 Hz unless set), equal amplitudes, phases
    drawn from ``seed``, starting at 0; the same RMS as a sine of ``amplitude``; periodic with
    1 / f0, for ``cycles`` periods (0 = endless).
    ``frequency`` unset means 0.5 Hz for sine, 0.7 Hz for sine_dwell, 1 Hz for random.
    A driver channel given as an array of profiles is their sum (:func:`profile_value`).
    """

    kind: str = param("constant", choices=("constant", "step", "ramp", "sine", "sine_dwell", "random"))
    amplitude: float = param(0.0)
    offset: float = param(0.0)
    start: float = param(0.0, unit="s", lo=0.0)
    rise_time: float = param(0.0, unit="s", lo=0.0)
    rate: float = param(0.0, unit="1/s")
    frequency: float | None = param(None, unit="Hz", lo=0.0, lo_open=True)
    cycles: float = param(1.0, lo=0.0)
    dwell: float = param(fmvss126.DWELL, unit="s", lo=0.0, hi=10.0, doc="sine_dwell: dwell time")
    direction: int = param(1, lo=-1, hi=1, doc="sine_dwell: +1 or -1")
    seed: int = param(0, lo=0, hi=2**32 - 1, doc="random: the phases' seed")

    def validate(self, source, prefix):
        if self.direction not in (1, -1):
            raise ConfigError(source, f"{prefix}.direction" if prefix else "direction",
                              self.direction, "must be +1 or -1")


RANDOM_HARMONICS = 16


def _multisine(theta, phases: np.ndarray) -> np.ndarray:
    """sum_k sin(2 pi k theta + phi_k), k = 1 .. n, at the phase ``theta`` (periods of f0)."""
    k = np.arange(1, phases.size + 1)
    return np.sin(2.0 * np.pi * np.multiply.outer(np.asarray(theta, float), k) + phases).sum(axis=-1)


@lru_cache(maxsize=64)
def _random_phases(seed: int) -> tuple[np.ndarray, float]:
    """The harmonics' phases from ``seed`` and the first zero of their sum in [0, 1) periods:
    the signal starts there, so it leaves the offset continuously, as a sine does."""
    phases = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, RANDOM_HARMONICS)
    grid = np.linspace(0.0, 1.0, 4097)
    values = _multisine(grid, phases)
    i = int(np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0])
    lo, hi = grid[i], grid[i + 1]
    for _ in range(50):                     # bisection to machine precision
        mid = 0.5 * (lo + hi)
        if np.sign(_multisine(mid, phases)) == np.sign(values[i]):
            lo = mid
        else:
            hi = mid
    return phases, 0.5 * (lo + hi)


def random_value(tau: float, amplitude: float, top_frequency: float, seed: int) -> float:
    """The multisine a sum_k sin(2 pi k f0 (tau + tau0) + phi_k), k = 1 .. 16,
    f0 = top_frequency / 16, a = amplitude / sqrt(16): RMS amplitude / sqrt(2), as a sine of
    ``amplitude``; phases phi_k uniform in [0, 2 pi) from ``seed``, tau0 the first zero of the
    sum (it starts at 0). A deterministic, smooth random steer (ISO 7401's random input) whose
    band the frequency sets."""
    phases, theta0 = _random_phases(seed)
    f0 = top_frequency / RANDOM_HARMONICS
    return float(amplitude / math.sqrt(RANDOM_HARMONICS) * _multisine(f0 * tau + theta0, phases))


def profile_value(p: Profile | tuple[Profile, ...], t: float) -> float:
    """The profile's value at time ``t`` [s]; an array of profiles: the sum of their values."""
    if isinstance(p, tuple):
        total = 0
        for q in p:      # a loop, not sum() over a generator: called by drivers at every tick
            total += profile_value(q, t)
        return total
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
    if p.kind == "random":
        f = 1.0 if p.frequency is None else p.frequency
        if p.cycles > 0.0 and tau * f / RANDOM_HARMONICS >= p.cycles:
            return p.offset
        return p.offset + random_value(tau, p.amplitude, f, p.seed)
    # sine
    f = 0.5 if p.frequency is None else p.frequency
    if p.cycles > 0.0 and tau * f >= p.cycles:
        return p.offset
    return p.offset + p.amplitude * math.sin(2.0 * math.pi * f * tau)
