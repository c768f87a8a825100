"""Derived channels: computed after a run from the recorded channels and the scenario.

Pure functions of numpy arrays (SI units, angles in rad). :func:`vehsim.run` adds
:func:`derived_channels` to the run's channels before anything is written, so they are in
``timeseries.parquet`` and ``run.rrd`` like any recorded channel (names and units in
:data:`vehsim.channels.DERIVED_CHANNELS`).

- ``yaw_rate_ref``: the seed 000 friction-bounded reference yaw rate (eqs 29-31).
- ``beta_rate``: d beta / dt, a Savitzky-Golay derivative (see :func:`beta_rate`).
- ``heading_rate``: d yaw / dt from the body rates; ``ax_ground``, ``ay_ground``: the CG's
  acceleration in the ground plane along and across the heading.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vehsim import metrics as mx
from vehsim.linear import bicycle_model

# Savitzky-Golay derivative of beta: a local quadratic least-squares fit over a centred 50 ms
# window. Zero phase (offline, both sides of each sample); its gain follows the exact
# derivative within 1 % up to 2 Hz (2.3 % at 3 Hz) and is down 3 dB at about 11 Hz, so handling
# content (< 3 Hz) passes and the step-to-step noise of a differentiated angle does not.
BETA_RATE_WINDOW = 0.05  # s
BETA_RATE_POLYORDER = 2


class YawRateRef(NamedTuple):
    """The reference yaw rate [rad/s] per sample and the road mu [-] it was bounded with."""

    values: np.ndarray
    mu: float


def front_steer(scenario, ch: dict[str, np.ndarray]) -> np.ndarray | None:
    """The driver's front road-wheel angle delta_f [rad]: the steering-wheel angle over the
    steering ratio, else ``cmd.steer_front`` (a replayed command); None when neither was
    recorded. The driver's, not the command's: a controller that adds front steer (AFS, the
    three-step's eq 42) must not move the reference it is judged against."""
    swa = ch.get("driver.steering_wheel_angle")
    if swa is not None:
        return swa / scenario.vehicle.steering.ratio
    return ch.get("cmd.steer_front")


def start_mu(scenario, ch: dict[str, np.ndarray]) -> float:
    """Road mu [-] under the CG at the first sample: the mu the reference yaw rate is bounded with."""
    return float(scenario.road.mu(ch["x"][0], ch["y"][0]))


def yaw_rate_ref(scenario, ch: dict[str, np.ndarray]) -> YawRateRef | None:
    """Seed 000 eqs 29-31: gamma* = min(|vx delta_f / (l (1 + K vx^2))|, 0.85 mu g / vx) sgn(delta_f).

    Linear bicycle model of the scenario's vehicle and tyre (K from its understeer gradient),
    mu of the road under the CG at the start, delta_f from :func:`front_steer` (NaN, before the
    first ECU update, taken as 0). None without a steering channel or samples.
    """
    delta = front_steer(scenario, ch)
    if delta is None or ch["t"].size == 0:
        return None
    ref = mx.YawReference.from_bicycle(bicycle_model(scenario.vehicle, scenario.tyre))
    mu0 = start_mu(scenario, ch)
    return YawRateRef(ref(np.nan_to_num(delta), ch["vx"], mu0), mu0)


def beta_rate(t: np.ndarray, beta: np.ndarray, window: float = BETA_RATE_WINDOW) -> np.ndarray:
    """d beta / dt [rad/s], smoothed: Savitzky-Golay (order 2) derivative over ``window`` [s].

    beta is unwrapped first (it jumps by 2 pi when driving backwards). The window shrinks
    (odd, >= 3 samples) for short records; fewer than 4 samples use np.gradient. Assumes the
    uniform sample time of a run.
    """
    b = np.unwrap(np.nan_to_num(np.asarray(beta, dtype=float)))
    return _smooth_derivative(np.asarray(t, dtype=float), b, window)


def savgol_derivative(y: np.ndarray, length: int, order: int, dt: float) -> np.ndarray:
    """First derivative of ``y`` (uniform step ``dt`` [s]) by Savitzky-Golay: the polynomial
    of ``order`` least-squares fitted over each odd window of ``length`` samples, differentiated
    at its centre; the first and last half-windows from the polynomial of the first and last
    window (scipy's ``savgol_filter(..., deriv=1, mode="interp")``, written here because
    importing scipy.signal takes longer than a short run: 1-2 s)."""
    m = length // 2
    x = np.arange(-m, m + 1, dtype=float)
    weights = np.linalg.pinv(np.vander(x, order + 1, increasing=True))[1] / dt
    out = np.empty(y.size)
    out[m:y.size - m] = np.correlate(y, weights, mode="valid")
    at = np.arange(length, dtype=float)
    for window, rows, local in ((y[:length], slice(0, m), at[:m]),
                                (y[-length:], slice(y.size - m, y.size), at[length - m:])):
        out[rows] = np.polyval(np.polyder(np.polyfit(at, window, order)), local) / dt
    return out


def wheel_slip_ratio(ch: dict[str, np.ndarray], wheel_y: np.ndarray, epsilon: float = 0.1) -> np.ndarray:
    """(n, 4) seed 002 eq 2.15 slip of the plant's wheels, (r omega - V) / max(|r omega|, |V|,
    epsilon), from the recorded omega_<w> re_<w> against each wheel centre's speed vx - r_z y_i
    (``wheel_y`` (4,) [m], steer neglected): the bounded slip a launching wheel has where the
    ISO slip of a car at rest has none; the truth a slip estimate without speed is held to."""
    ground = ch["vx"][:, None] - ch["yaw_rate"][:, None] * np.asarray(wheel_y)[None, :]
    rim = np.stack([ch[f"omega_{w}"] * ch[f"re_{w}"] for w in ("fl", "fr", "rl", "rr")], axis=1)
    return (rim - ground) / np.maximum(np.maximum(np.abs(rim), np.abs(ground)), epsilon)


def mean_road_mu(ch: dict[str, np.ndarray]) -> np.ndarray:
    """Mean road mu under the four tyres [-] per sample."""
    return np.mean([ch[f"mu_road_{w}"] for w in ("fl", "fr", "rl", "rr")], axis=0)


def phase_band(band: mx.PhasePlaneBand | mx.PhasePlaneTable, scenario,
               ch: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seed 000 eq 32 band parameters per sample: A [1/s], B1, B2 [rad/s].

    A table is looked up at (vx, delta_f, mean road mu) of each sample; a fixed band is
    broadcast. Without a steering channel delta_f is taken as 0.
    """
    n = ch["t"].size
    if isinstance(band, mx.PhasePlaneBand):
        return tuple(np.full(n, v) for v in (band.slope, band.lower, band.upper))  # type: ignore[return-value]
    delta = front_steer(scenario, ch)
    delta = np.zeros(n) if delta is None else np.nan_to_num(delta)
    return band.lookup(ch["vx"], delta, mean_road_mu(ch))


def heading_rate(roll: np.ndarray, pitch: np.ndarray, pitch_rate: np.ndarray, yaw_rate: np.ndarray) -> np.ndarray:
    """d yaw / dt [rad/s] of the Z-Y-X Euler angles from the body rates q, r [rad/s]:
    (q sin(roll) + r cos(roll)) / cos(pitch). The chassis yaw_rate r is about the rolled body
    axis; this is the heading's rate about world z, what ground-fixed references compare."""
    return (pitch_rate * np.sin(roll) + yaw_rate * np.cos(roll)) / np.cos(pitch)


def ground_plane_acceleration(ch: dict[str, np.ndarray], window: float = BETA_RATE_WINDOW) -> tuple[np.ndarray, np.ndarray]:
    """(along, across) the heading [m/s^2]: the CG's acceleration in the ground plane (world
    x-y) in the frame of the heading, gravity excluded: the world velocity R(roll, pitch, yaw)
    (vx, vy, vz) differentiated as beta is (Savitzky-Golay, ``window`` [s]), turned by -yaw.
    Unlike the chassis-frame ax, ay it does not tilt with roll and pitch."""
    r, p, y = ch["roll"], ch["pitch"], ch["yaw"]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    vx, vy, vz = ch["vx"], ch["vy"], ch["vz"]
    # rows 1 and 2 of Rz(yaw) Ry(pitch) Rx(roll) applied to the chassis velocity
    vwx = cy * cp * vx + (cy * sp * sr - sy * cr) * vy + (cy * sp * cr + sy * sr) * vz
    vwy = sy * cp * vx + (sy * sp * sr + cy * cr) * vy + (sy * sp * cr - cy * sr) * vz
    awx, awy = (_smooth_derivative(ch["t"], v, window) for v in (vwx, vwy))
    return cy * awx + sy * awy, -sy * awx + cy * awy


def _smooth_derivative(t: np.ndarray, v: np.ndarray, window: float) -> np.ndarray:
    """dv/dt by the order-2 Savitzky-Golay derivative over ``window`` [s] (odd, >= 3 samples,
    shrunk for short records; np.gradient below 4 samples); a uniform sample time."""
    n = t.size
    if n < 2:
        return np.zeros(n)
    dt = (t[-1] - t[0]) / (n - 1)
    if n <= BETA_RATE_POLYORDER + 1:
        return np.gradient(v, dt)
    longest = n if n % 2 else n - 1  # savgol needs an odd window no longer than the record
    return savgol_derivative(v, min(max(round(window / dt) | 1, 3), longest), BETA_RATE_POLYORDER, dt)


def derived_channels(scenario, ch: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The derived channels of a run (``yaw_rate_ref`` only when steering was recorded)."""
    ax_g, ay_g = ground_plane_acceleration(ch)
    out = {"beta_rate": beta_rate(ch["t"], ch["beta"]),
           "heading_rate": heading_rate(ch["roll"], ch["pitch"], ch["pitch_rate"], ch["yaw_rate"]),
           "ax_ground": ax_g, "ay_ground": ay_g,
           "fy_front": ch["fy_fl"] + ch["fy_fr"], "fy_rear": ch["fy_rl"] + ch["fy_rr"]}
    ref = yaw_rate_ref(scenario, ch)
    if ref is not None:
        out["yaw_rate_ref"] = ref.values
    return out
