"""Run metrics computed from the recorded channels (each with its unit)."""

from __future__ import annotations

import math

import numpy as np

from vehsim.jitcache import numba  # numba, with the kernel cache keyed to this source

# The references are ECU-side definitions (controllers.common); the metrics use them.
from controllers.common.phase_plane import PhasePlaneBand, PhasePlaneTable, band_excess  # noqa: F401
from controllers.common.reference import SEED000_YAW_MARGIN, YawReference  # noqa: F401


def _metric(value: float, unit: str) -> dict:
    return {"value": float(value), "unit": unit}


def _max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else float("nan")


def run_metrics(channels: dict[str, np.ndarray]) -> dict[str, dict]:
    """The basic metrics of any run: peaks of ay, beta, yaw rate; distance; final speed."""
    t = channels["t"]
    x, y = channels["x"], channels["y"]
    distance = float(np.sum(np.hypot(np.diff(x), np.diff(y)))) if t.size > 1 else 0.0
    return {
        "max_abs_ay": _metric(_max_abs(channels["ay"]), "m/s^2"),
        "max_abs_beta": _metric(_max_abs(channels["beta"]), "rad"),
        "max_abs_yaw_rate": _metric(_max_abs(channels["yaw_rate"]), "rad/s"),
        "distance": _metric(distance, "m"),
        "final_speed": _metric(channels["speed"][-1] if t.size else float("nan"), "m/s"),
        "duration": _metric(t[-1] + (t[1] - t[0]) if t.size > 1 else 0.0, "s"),
    }


# ---------------------------------------------------------------------------------------------
# Metric library: pure functions of recorded signals (numpy arrays, SI units, angles in rad).
# Functions named after a metric return ``{"value", "unit"}`` dicts (or a dict of them);
# the signal helpers (``first_crossing``, ``distance_to_polyline``) return plain floats/arrays.
# ---------------------------------------------------------------------------------------------



def first_crossing(t: np.ndarray, x: np.ndarray, level: float, t_from: float | None = None,
                   rising: bool = True) -> float:
    """First time at or after ``t_from`` at which ``x`` reaches ``level`` (linear interpolation).

    ``rising``: ``x`` goes from below to at-or-above ``level``; else from above to at-or-below.
    Returns NaN when it never does. A sample already at the level counts (returns its time).
    """
    t = np.asarray(t, dtype=float)
    d = np.asarray(x, dtype=float) - level
    if not rising:
        d = -d
    i0 = 0 if t_from is None else int(np.searchsorted(t, t_from))
    idx = np.nonzero(d[i0:] >= 0.0)[0]
    if idx.size == 0:
        return float("nan")
    i = i0 + int(idx[0])
    if i == 0 or d[i - 1] >= 0.0:
        return float(t[i])
    frac = -d[i - 1] / (d[i] - d[i - 1])
    tc = float(t[i - 1] + frac * (t[i] - t[i - 1]))
    return tc if t_from is None else max(tc, float(t_from))


def _polyline(path: np.ndarray) -> np.ndarray:
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2:
        raise ValueError(f"reference path must be an (N >= 2, 2) array of x, y; got shape {p.shape}")
    return p


def distance_to_polyline(x: np.ndarray, y: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Signed distance [m] of each point (x, y) to the polyline ``path`` (N, 2).

    Positive when the point lies to the left of the path's direction of travel (the side of the
    nearest segment, by the cross product; the first nearest where two are as near)."""
    p = _polyline(path)
    a, b = p[:-1], p[1:]
    ab = b - a
    len2 = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
    px, py = np.atleast_1d(np.asarray(x, dtype=float)), np.atleast_1d(np.asarray(y, dtype=float))
    out = np.empty(px.shape)
    _signed_distances(px.ravel(), py.ravel(), np.ascontiguousarray(a), np.ascontiguousarray(ab), len2,
                      out.reshape(-1))
    return out


@numba.njit(cache=True)
def _signed_distances(px, py, a, ab, len2, out):
    """The kernel of :func:`distance_to_polyline`: every sample against every segment (a 10 s
    run against a 1240-point course: 12 million foot points, 25 x faster than NumPy in
    chunks and without its (samples x segments) temporaries)."""
    for i in range(px.size):
        best, k = np.inf, 0
        for j in range(a.shape[0]):
            u = ((px[i] - a[j, 0]) * ab[j, 0] + (py[i] - a[j, 1]) * ab[j, 1]) / len2[j]
            u = min(max(u, 0.0), 1.0)
            d2 = (px[i] - (a[j, 0] + u * ab[j, 0])) ** 2 + (py[i] - (a[j, 1] + u * ab[j, 1])) ** 2
            if d2 < best:
                best, k = d2, j
        side = ab[k, 0] * (py[i] - a[k, 1]) - ab[k, 1] * (px[i] - a[k, 0])
        out[i] = (-1.0 if side < 0.0 else 1.0) * math.sqrt(best)


def path_deviation(x: np.ndarray, y: np.ndarray, path: np.ndarray) -> dict[str, dict]:
    """Deviation of the CG track from a reference polyline (N, 2): max |d| and RMS of d [m]."""
    d = distance_to_polyline(x, y, path)
    return {"path_deviation_max": _metric(_max_abs(d), "m"),
            "path_deviation_rms": _metric(np.sqrt(np.mean(d * d)) if d.size else np.nan, "m")}


def steering_effort(t: np.ndarray, steering_wheel_angle: np.ndarray) -> dict:
    """Steering effort as the RMS steering-wheel rate [rad/s] over the record.

    A kinematic proxy (no steering torque is modelled): sqrt(mean((d swa/dt)^2)), the rate from
    np.gradient. Larger values mean a busier driver/controller.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return _metric(np.nan, "rad/s")
    rate = np.gradient(np.asarray(steering_wheel_angle, dtype=float), t)
    return _metric(np.sqrt(np.mean(rate * rate)), "rad/s")


def chattering_index(t: np.ndarray, u: np.ndarray, unit: str = "-") -> dict:
    """Chattering index of any command: total variation per second, sum|diff u| / duration.

    The unit is ``unit``/s (pass the command's unit, e.g. "N m" for a motor torque).
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2 or t[-1] <= t[0]:
        return _metric(np.nan, f"{unit}/s")
    tv = float(np.sum(np.abs(np.diff(np.asarray(u, dtype=float)))))
    return _metric(tv / (t[-1] - t[0]), f"{unit}/s")


def stopping_distance(t: np.ndarray, x: np.ndarray, y: np.ndarray, speed: np.ndarray,
                      t_brake: float, v_stop: float = 0.1) -> dict:
    """Path length [m] travelled from ``t_brake`` until the speed first falls to ``v_stop`` m/s.

    NaN when the car does not stop within the record (a stop must be seen, not extrapolated).
    """
    t = np.asarray(t, dtype=float)
    t_stop = first_crossing(t, speed, v_stop, t_from=t_brake, rising=False)
    if not np.isfinite(t_stop):
        return _metric(np.nan, "m")
    return _metric(path_length(t, x, y, t_brake, t_stop), "m")


def path_length(t, x, y, t0: float, t1: float) -> float:
    """Path length [m] of the CG from t0 to t1 (interpolated at both ends)."""
    t = np.asarray(t, dtype=float)
    inner = (t > t0) & (t < t1)
    px = np.concatenate([[np.interp(t0, t, x)], np.asarray(x)[inner], [np.interp(t1, t, x)]])
    py = np.concatenate([[np.interp(t0, t, y)], np.asarray(y)[inner], [np.interp(t1, t, y)]])
    return float(np.sum(np.hypot(np.diff(px), np.diff(py))))


def braking_deviation(t: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray,
                      t_brake: float, t_end: float | None = None) -> dict[str, dict]:
    """Lateral deviation and heading change at the end of a braking run (split-mu braking).

    Reference: the straight line through the CG at ``t_brake`` along the heading (yaw) there.
    ``lateral_deviation`` [m] is the signed offset at ``t_end`` (default: end of record), + to
    the left of that line; ``heading_change`` [rad] is yaw(t_end) - yaw(t_brake) (+ = to the
    left). The recorded yaw is wrapped to (-pi, pi]: it is unwrapped first, so a heading that
    crosses +-pi (a car braking along -x) is measured right.
    """
    t = np.asarray(t, dtype=float)
    t_end = float(t[-1]) if t_end is None else t_end
    yaw = np.unwrap(np.asarray(yaw, dtype=float))
    x0, y0, psi0 = (float(np.interp(t_brake, t, s)) for s in (x, y, yaw))
    x1, y1, psi1 = (float(np.interp(t_end, t, s)) for s in (x, y, yaw))
    lateral = -np.sin(psi0) * (x1 - x0) + np.cos(psi0) * (y1 - y0)
    return {"lateral_deviation": _metric(lateral, "m"),
            "heading_change": _metric(psi1 - psi0, "rad")}


def peak_slip(t: np.ndarray, kappa: np.ndarray, t_from: float, t_to: float | None = None) -> dict[str, dict]:
    """Peak |longitudinal slip| [-] of the wheels from ``t_from`` to ``t_to`` (default the end):
    ``kappa`` (n, 4), the ISO slip of each wheel (fl fr rl rr). ``peak_slip`` over the four
    wheels, ``peak_slip_<w>`` signed (the slip of largest magnitude, - braking)."""
    t = np.asarray(t, dtype=float)
    k = np.asarray(kappa, dtype=float)
    on = (t >= t_from) & (t <= (t[-1] if t_to is None else t_to)) & np.all(np.isfinite(k), axis=1)
    if not np.any(on):
        return {"peak_slip": _metric(np.nan, "-")}
    k = k[on]
    at = np.argmax(np.abs(k), axis=0)
    signed = k[at, np.arange(k.shape[1])]
    out = {"peak_slip": _metric(float(np.max(np.abs(signed))), "-")}
    out |= {f"peak_slip_{w}": _metric(s, "-") for w, s in zip(("fl", "fr", "rl", "rr"), signed)}
    return out


def traction_efficiency(t: np.ndarray, fx: np.ndarray, fz: np.ndarray, mu: np.ndarray,
                        wheels: np.ndarray, t_from: float, t_to: float) -> dict:
    """Mean over [t_from, t_to] of sum |Fx| / sum (mu Fz) over the ``wheels`` (bool (4,)) [-]:
    the share of the road's friction the tyres turn into longitudinal force (1 = every tyre at
    mu Fz; a Magic Formula tyre peaks at about its D / Fz times mu)."""
    t = np.asarray(t, dtype=float)
    on = (t >= t_from) & (t <= t_to)
    w = np.asarray(wheels, bool)
    if not np.any(on) or not np.any(w):
        return _metric(np.nan, "-")
    used = np.abs(np.asarray(fx)[on][:, w]).sum(axis=1)
    available = (np.asarray(mu)[on][:, w] * np.asarray(fz)[on][:, w]).sum(axis=1)
    ok = available > 1.0
    return _metric(float(np.mean(used[ok] / available[ok])) if np.any(ok) else np.nan, "-")


def yaw_rate_error(yaw_rate: np.ndarray, reference: np.ndarray,
                   mask: np.ndarray | None = None) -> dict[str, dict]:
    """Yaw-rate tracking error e = r - r_ref (seed 000 eq 41): max |e| and RMS [rad/s].

    ``mask`` (bool) restricts the evaluation, e.g. to the manoeuvre window.
    """
    e = np.asarray(yaw_rate, dtype=float) - np.asarray(reference, dtype=float)
    if mask is not None:
        e = e[np.asarray(mask, dtype=bool)]
    return {"yaw_rate_error_max": _metric(_max_abs(e), "rad/s"),
            "yaw_rate_error_rms": _metric(np.sqrt(np.mean(e * e)) if e.size else np.nan, "rad/s")}


def peak_sideslip(beta: np.ndarray) -> dict:
    """Peak body sideslip max |beta| [rad] (the channel is 0 below 0.1 m/s)."""
    return _metric(_max_abs(np.asarray(beta, dtype=float)), "rad")


def phase_plane_excursion(t: np.ndarray, excess: np.ndarray) -> dict[str, dict]:
    """Excursion outside the beta-betadot region from the per-sample ``excess`` [rad/s].

    ``excess`` comes from ``PhasePlaneBand.excess`` or ``PhasePlaneTable.excess``; beta_dot may
    be np.gradient(beta, t) of the recorded sideslip. Returns the time spent outside [s] (sample
    count x step) and the maximum excess of A beta + beta_dot beyond the band [rad/s] (the
    distance measured along the beta_dot axis).
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(excess, dtype=float)
    dt = np.gradient(t) if t.size > 1 else np.zeros_like(t)
    outside = e > 0.0
    return {"phase_plane_time_outside": _metric(np.sum(dt[outside]), "s"),
            "phase_plane_max_excess": _metric(np.max(e) if e.size else np.nan, "rad/s")}


def convergence_time(t: np.ndarray, error: np.ndarray, threshold: float,
                     t_from: float | None = None) -> float:
    """Time [s] after ``t_from`` (default t[0]) from which |error| stays below ``threshold``.

    Plain float: 0 when it is below throughout, NaN when the last sample is still at or above
    the threshold (never converged within the record). Resolution: one sample.
    """
    t = np.asarray(t, dtype=float)
    t0 = float(t[0]) if t_from is None else float(t_from)
    sel = t >= t0
    tt, ee = t[sel], np.abs(np.asarray(error, dtype=float)[sel])
    if tt.size == 0:
        return float("nan")
    above = np.nonzero(ee >= threshold)[0]
    if above.size == 0:
        return 0.0
    last = int(above[-1])
    if last == tt.size - 1:
        return float("nan")
    return float(tt[last + 1] - t0)


def estimator_error(t: np.ndarray, estimate: np.ndarray, truth: np.ndarray, threshold: float,
                    unit: str, t_from: float | None = None) -> dict[str, dict]:
    """Estimator error e = estimate - truth after ``t_from``: max |e|, RMS, convergence time.

    ``threshold`` (in ``unit``) defines convergence (see ``convergence_time``).
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(estimate, dtype=float) - np.asarray(truth, dtype=float)
    sel = t >= (t[0] if t_from is None else t_from)
    es = e[sel]
    return {"estimator_error_max": _metric(_max_abs(es), unit),
            "estimator_error_rms": _metric(np.sqrt(np.mean(es * es)) if es.size else np.nan, unit),
            "estimator_convergence_time": _metric(convergence_time(t, e, threshold, t_from), "s")}
