"""The truth a tyre-force virtual sensor is judged against (seed 004), from a run's recorded
plant channels and the plant's own tyre; the ECU never sees any of it.

* Per-axle lateral force: the derived ``fy_front`` = fy_fl + fy_fr, ``fy_rear`` (each tyre's
  Fy in its wheel frame), per-wheel Fx: ``fx_<w>``, sideslip: ``beta``.
* The axle cornering stiffness an estimate should converge to in the linear range: the sum of
  the plant tyre's |dFy/dalpha| at zero slip and camber (MF 4.E25) at each wheel's current
  load ``fz_<w>`` [N/rad].
* Errors: RMSE, NRMSE = RMSE / (max - min) of the truth over the window evaluated (the range
  normalisation usual for force estimators, and the issue's) and the relative RMSE = RMSE /
  RMS of the truth, the stricter one (a sinusoid's RMS is 0.35 of its range, so a 10 % gain
  error is a 10 % relative RMSE but a 3.5 % NRMSE). A channel whose range is small, such as the
  front Fx of a rear-driven car when it is not braking, has large normalised errors for a small
  error: the RMSE is reported beside them.
"""

from __future__ import annotations

import math

import numpy as np

from vehsim.channels import WHEEL_SUFFIXES
from vehsim.tyre.magic_formula import MagicFormulaTyre, cornering_stiffness

AXLES = ("front", "rear")


def axle_cornering_stiffness(tyre: MagicFormulaTyre, fz: np.ndarray) -> np.ndarray:
    """(n, 2) front and rear axle cornering stiffness [N/rad] at wheel loads ``fz`` (n, 4) [N]."""
    fz = np.asarray(fz, float)
    c = cornering_stiffness(tyre, fz.ravel()).reshape(fz.shape)
    return np.column_stack([c[:, 0] + c[:, 1], c[:, 2] + c[:, 3]])


def rmse(estimate: np.ndarray, truth: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(estimate) - np.asarray(truth)) ** 2)))


def nrmse(estimate: np.ndarray, truth: np.ndarray) -> float:
    """RMSE / (max - min) of ``truth`` [-] (NaN for a constant truth)."""
    span = float(np.ptp(truth))
    return rmse(estimate, truth) / span if span > 0.0 else math.nan


def relative_rmse(estimate: np.ndarray, truth: np.ndarray) -> float:
    """RMSE / RMS of ``truth`` [-]."""
    rms = float(np.sqrt(np.mean(np.asarray(truth) ** 2)))
    return rmse(estimate, truth) / rms if rms > 0.0 else math.nan


def _force_errors(estimate: np.ndarray, truth: np.ndarray) -> dict:
    return {"rmse_N": rmse(estimate, truth), "nrmse": nrmse(estimate, truth),
            "relative_rmse": relative_rmse(estimate, truth), "range_N": float(np.ptp(truth))}


def tyre_force_errors(res, pid: str, start: float = 5.0, every: int = 10) -> dict:
    """Errors of estimator ``pid``'s ``beta``, ``fy_front``, ``fy_rear``, ``fx_<w>``,
    ``c_front``, ``c_rear`` in run ``res`` (a :class:`vehsim.sim.RunResult`) from ``start`` [s]
    (the filter's start-up left out; a run must have started its manoeuvre later), on every ``every``-th sample (the plant's 1 kHz; an
    estimator at 100 Hz holds its value in between).

    ``stiffness``: per axle, the estimate's and the reference's mean over the second half of
    the window and the mean relative error over it (the reference at the current load).
    """
    keep = np.flatnonzero(res["t"] >= start)[::every]

    def ch(name):
        return np.asarray(res[name])[keep]

    out = {"beta_rms_deg": math.degrees(rmse(ch(f"est.{pid}.beta"), ch("beta"))),
           "beta_max_error_deg": math.degrees(float(np.max(np.abs(ch(f"est.{pid}.beta") - ch("beta"))))),
           "beta_peak_deg": math.degrees(float(np.max(np.abs(ch("beta")))))}
    for axle in AXLES:
        out[f"fy_{axle}"] = _force_errors(ch(f"est.{pid}.fy_{axle}"), ch(f"fy_{axle}"))
    for w in WHEEL_SUFFIXES:
        out[f"fx_{w}"] = _force_errors(ch(f"est.{pid}.fx_{w}"), ch(f"fx_{w}"))
    reference = axle_cornering_stiffness(res.scenario.tyre, np.column_stack([ch(f"fz_{w}") for w in WHEEL_SUFFIXES]))
    half = slice(len(keep) // 2, None)
    out["stiffness"] = {}
    for i, axle in enumerate(AXLES):
        est = ch(f"est.{pid}.c_{axle}")[half]
        ref = reference[half, i]
        out["stiffness"][axle] = {"estimate_N_per_rad": float(np.mean(est)), "reference_N_per_rad": float(np.mean(ref)),
                                  "mean_relative_error": float(np.mean(np.abs(est - ref) / ref))}
    return out
