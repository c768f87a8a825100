"""FMVSS 126 (49 CFR 571.126) / UN R13-H Annex 9 sine with dwell: profile, A, series, metrics.

Clauses (FMVSS 126; UN R13-H Annex 9 has the same manoeuvre and limits):
- S7.6 slowly increasing steer (SIS): 80 +- 2 km/h, steering ramp 13.5 deg/s until about
  0.5 g; S7.6.1: "A" is the steering-wheel angle giving 0.3 g, by linear regression, to the
  nearest 0.1 deg per test; the absolute values of the six tests are averaged and rounded to
  0.1 deg. ASSUMPTION: the regression uses the samples with 0.1 g <= |ay| <= 0.375 g (the
  NHTSA laboratory test procedure's window, not the rule text; ``fit_range`` changes it).
- S7.9.1: a 0.7 Hz sine with a 500 ms delay (dwell) beginning at the second peak amplitude:
  first half-cycle 0..T/2, second half-cycle to its peak at 3T/4, hold 0.5 s, then the last
  quarter back to zero (T = 1/0.7 s); completes at T + 0.5 s = 1.929 s.
- S7.9.3-4: first run 1.5 A, then +0.5 A per run; the final run is the greater of 6.5 A and
  270 deg, provided 6.5 A <= 300 deg; if any 0.5 A increment up to 6.5 A exceeds 300 deg the
  final run is 300 deg.
- S7.11 (data processing): beginning of steer (BOS) = first instant |SWA| reaches 5 deg in
  the direction of the first half-cycle; completion of steer (COS) = the instant the SWA
  returns to zero at the end of the manoeuvre.
- S5.2.1 / S5.2.2 lateral stability: yaw rate at COS + 1.0 s <= 35 % and at COS + 1.75 s
  <= 20 % of the first peak yaw rate recorded after the steering wheel angle changes sign
  (between the first and second steering peaks), same run.
- S5.3 responsiveness: lateral displacement of the CG from its initial straight path, 1.07 s
  after BOS, >= 1.83 m (GVWR <= 3500 kg) or >= 1.52 m (GVWR > 3500 kg), in runs with a
  commanded amplitude of 5 A or more. The rule double-integrates the measured ay; here the
  recorded CG track (x, y) is used directly, relative to the line through the CG at BOS along
  the course of the CG over the 0.25 s before BOS (the straight approach).
Angles: rad inside; the rule's degree figures (5, 270, 300 deg, A rounded to 0.1 deg) are
converted at the edges and named ``*_deg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehsim.metrics import first_crossing
from vehsim.vehicle import GRAVITY

FREQUENCY = 0.7          # Hz, S7.9.1
DWELL = 0.5              # s, S7.9.1
SIS_RATE_DEG = 13.5      # deg/s, S7.6 steering ramp rate
SIS_SPEED = 80.0 / 3.6   # m/s, S7.6 / S7.9.2


@dataclass(frozen=True)
class SineWithDwellTiming:
    """Event times [s] from the start of the profile: first peak, sign change (end of the
    first half-cycle), second peak (dwell start), dwell end, completion of steer."""
    first_peak: float
    sign_change: float
    second_peak: float
    dwell_end: float
    completion: float


def timing(frequency: float = FREQUENCY, dwell: float = DWELL) -> SineWithDwellTiming:
    period = 1.0 / frequency
    return SineWithDwellTiming(0.25 * period, 0.5 * period, 0.75 * period,
                               0.75 * period + dwell, period + dwell)


def sine_with_dwell(t, amplitude: float, *, t_start: float = 0.0, direction: int = 1,
                    frequency: float = FREQUENCY, dwell: float = DWELL) -> np.ndarray:
    """S7.9.1 steering-wheel angle at times ``t`` [s]; linear in ``amplitude`` (the result has
    the amplitude's unit: pass rad inside the simulator, deg for a deg-driven robot).

    ``direction`` +1 starts with a positive (left, counterclockwise) half-cycle, -1 mirrors.
    Zero before ``t_start`` and after completion.
    """
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1; got {direction}")
    ev = timing(frequency, dwell)
    tau = np.asarray(t, dtype=float) - t_start
    w = 2.0 * math.pi * frequency
    sine = np.sin(w * np.where(tau < ev.second_peak, tau, tau - dwell))
    out = np.where(tau < ev.second_peak, sine,
                   np.where(tau < ev.dwell_end, -1.0, sine))
    out = np.where((tau < 0.0) | (tau >= ev.completion), 0.0, out)
    return direction * amplitude * out


def sis_steering(t, *, t_start: float = 0.0, direction: int = 1,
                 rate: float = math.radians(SIS_RATE_DEG)) -> np.ndarray:
    """S7.6 slowly increasing steer: a ramp of ``rate`` [rad/s] from ``t_start`` [rad]."""
    return direction * rate * np.maximum(np.asarray(t, dtype=float) - t_start, 0.0)


@dataclass(frozen=True)
class SisResult:
    """One SIS test: steering-wheel angle [rad] at the target ay by regression of SWA on ay
    over the fit window, the slope [rad/(m/s^2)], and the number of samples used."""
    angle: float
    slope: float
    intercept: float
    samples: int

    @property
    def angle_deg(self) -> float:
        """|A| of this test in deg, to the nearest 0.1 deg (S7.6.1)."""
        return round(abs(math.degrees(self.angle)), 1)


def sis_angle(steering_wheel_angle, ay, *, ay_target: float = 0.3 * GRAVITY,
              fit_range: tuple[float, float] = (0.1 * GRAVITY, 0.375 * GRAVITY)) -> SisResult:
    """S7.6.1: SWA [rad] at |ay| = ``ay_target`` [m/s^2] by linear regression of one test.

    Uses samples with fit_range[0] <= |ay| <= fit_range[1] (see the module note), before the
    first time |ay| exceeds fit_range[1] (the linear part of the ramp).
    """
    d = np.asarray(steering_wheel_angle, dtype=float)
    a = np.abs(np.asarray(ay, dtype=float))
    over = np.nonzero(a > fit_range[1])[0]
    end = int(over[0]) if over.size else a.size
    sel = np.zeros(a.size, bool)
    sel[:end] = (a[:end] >= fit_range[0]) & (a[:end] <= fit_range[1])
    if np.count_nonzero(sel) < 3:
        raise ValueError(f"slowly increasing steer: fewer than 3 samples with |ay| in "
                         f"{fit_range} m/s^2")
    slope, intercept = np.polyfit(a[sel], d[sel], 1)
    return SisResult(float(slope * ay_target + intercept), float(slope), float(intercept),
                     int(np.count_nonzero(sel)))


def amplitude_a(tests: list[SisResult]) -> float:
    """S7.6.1: A [rad] = mean of the tests' |A| (each to 0.1 deg), rounded to 0.1 deg."""
    if not tests:
        raise ValueError("no slowly increasing steer tests")
    mean_deg = float(np.mean([r.angle_deg for r in tests]))
    return math.radians(round(mean_deg, 1))


def amplitude_series(a: float, *, first: float = 1.5, step: float = 0.5,
                     final_min_deg: float = 270.0, cap_deg: float = 300.0) -> tuple[float, ...]:
    """S7.9.3-4: the sine-with-dwell amplitudes [rad] of one series for A = ``a`` [rad].

    1.5 A, 2 A, ... in 0.5 A steps up to the final amplitude: max(6.5 A, 270 deg) when
    6.5 A <= 300 deg, else 300 deg; no run exceeds the final one, which is always included.
    """
    if a <= 0:
        raise ValueError(f"A must be > 0 rad; got {a}")
    final_cap, final_min = math.radians(cap_deg), math.radians(final_min_deg)
    final = max(6.5 * a, final_min) if 6.5 * a <= final_cap + 1e-12 else final_cap
    out, k = [], 0
    while True:
        amp = (first + step * k) * a
        if amp > final + 1e-9:
            break
        out.append(amp)
        k += 1
    if not out or abs(out[-1] - final) > 1e-9:
        out.append(final)
    return tuple(out)


@dataclass(frozen=True)
class SwdCriteria:
    """S5.2 / S5.3 limits. ``displacement_min`` follows the GVWR: 1.83 m (<= 3500 kg) else
    1.52 m (``for_gvwr``). ``responsiveness_from`` in units of A (5 A)."""
    yaw_ratio_1s: float = 0.35
    yaw_ratio_175s: float = 0.20
    displacement_min: float = 1.83
    displacement_time: float = 1.07
    responsiveness_from: float = 5.0
    bos_threshold: float = math.radians(5.0)

    @classmethod
    def for_gvwr(cls, gvwr: float) -> SwdCriteria:
        return cls(displacement_min=1.83 if gvwr <= 3500.0 else 1.52)


@dataclass(frozen=True)
class SwdRunResult:
    """One sine-with-dwell run. Times [s], yaw rates [rad/s], displacement [m] (signed: + in the
    direction of the first half-cycle). ``passed_responsiveness`` is None when the run's
    amplitude is below 5 A (the criterion does not apply). ``failure``: why a run that could
    not be evaluated failed (``SwdRunResult.failed``), else None."""
    amplitude: float
    t_bos: float
    t_cos: float
    peak_yaw_rate: float
    t_peak: float
    yaw_ratio_1s: float
    yaw_ratio_175s: float
    lateral_displacement: float
    passed_stability: bool
    passed_responsiveness: bool | None
    failure: str | None = None

    @classmethod
    def failed(cls, amplitude: float, cause: str) -> SwdRunResult:
        """A run that diverged (rollover, NaN) or whose record cannot be evaluated: a FAIL of
        the run. The lateral stability criterion (S5.2) counts as failed; the measures are
        NaN and responsiveness (S5.3) is not assessed (None)."""
        nan = float("nan")
        return cls(float(amplitude), nan, nan, nan, nan, nan, nan, nan, False, None, str(cause))

    @property
    def passed(self) -> bool:
        return self.passed_stability and self.passed_responsiveness is not False

    def as_metrics(self) -> dict[str, dict]:
        return {"swd_amplitude": {"value": self.amplitude, "unit": "rad"},
                "swd_t_bos": {"value": self.t_bos, "unit": "s"},
                "swd_t_cos": {"value": self.t_cos, "unit": "s"},
                "swd_peak_yaw_rate": {"value": self.peak_yaw_rate, "unit": "rad/s"},
                "swd_yaw_ratio_1s": {"value": 100.0 * self.yaw_ratio_1s, "unit": "%"},
                "swd_yaw_ratio_1_75s": {"value": 100.0 * self.yaw_ratio_175s, "unit": "%"},
                "swd_lateral_displacement": {"value": self.lateral_displacement, "unit": "m"},
                "swd_passed": {"value": float(self.passed), "unit": "-"}}


def sine_with_dwell_metrics(t, steering_wheel_angle, yaw_rate, x, y, *, amplitude: float,
                            a: float, criteria: SwdCriteria = SwdCriteria(),
                            straight_window: float = 0.25) -> SwdRunResult:
    """S5.2, S5.3 and S7.11 evaluation of one run.

    ``t`` [s], SWA [rad], yaw rate [rad/s], CG ``x, y`` [m] (world); ``amplitude`` the run's
    commanded amplitude and ``a`` the quantity A [rad]. The initial straight path is the line
    through the CG at BOS along the CG's course over the ``straight_window`` s before BOS.
    Raises ValueError when the record does
    not contain the whole manoeuvre plus 1.75 s.
    """
    t = np.asarray(t, dtype=float)
    d = np.asarray(steering_wheel_angle, dtype=float)
    r = np.asarray(yaw_rate, dtype=float)
    k_first = int(np.argmax(np.abs(d) >= criteria.bos_threshold))
    if abs(d[k_first]) < criteria.bos_threshold:
        raise ValueError("steering never reaches the 5 deg beginning-of-steer threshold")
    s1 = float(np.sign(d[k_first]))                       # direction of the first half-cycle
    t_bos = first_crossing(t, s1 * d, criteria.bos_threshold)
    t_change = first_crossing(t, s1 * d, 0.0, t_from=t_bos, rising=False)
    # second half-cycle extreme, then the return to zero = completion of steer
    after = t >= t_change
    k2 = int(np.argmin(s1 * d[after])) + int(np.argmax(after))
    t_cos = first_crossing(t, -s1 * d, 0.0, t_from=t[k2], rising=False)
    if not (np.isfinite(t_change) and np.isfinite(t_cos)) or t[-1] < t_cos + 1.75:
        raise ValueError("record must contain the whole sine with dwell and 1.75 s after COS")
    # first yaw-rate peak (in the second half-cycle's direction) after the sign change
    seg = -s1 * r[after]
    from scipy.signal import find_peaks   # 0.5 s of import: only when a run is evaluated

    peaks, _ = find_peaks(seg, prominence=0.01 * max(float(np.max(np.abs(r))), 1e-12))
    peaks = peaks[seg[peaks] > 0]
    kp = int(peaks[0]) if peaks.size else int(np.argmax(seg))
    kp += int(np.argmax(after))
    peak = float(r[kp])
    ratio_1 = float(np.interp(t_cos + 1.0, t, r)) / peak
    ratio_175 = float(np.interp(t_cos + 1.75, t, r)) / peak
    # lateral displacement from the initial straight path (line through the CG at BOS)
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    x0, y0 = np.interp(t_bos, t, x), np.interp(t_bos, t, y)
    t_a = max(float(t[0]), t_bos - straight_window)
    if t_bos - t_a < 1e-6:
        raise ValueError("no record before the beginning of steer to define the straight path")
    course = math.atan2(y0 - np.interp(t_a, t, y), x0 - np.interp(t_a, t, x))
    t_d = t_bos + criteria.displacement_time
    lat = (-math.sin(course) * (np.interp(t_d, t, x) - x0)
           + math.cos(course) * (np.interp(t_d, t, y) - y0))
    disp = s1 * float(lat)
    stable = ratio_1 <= criteria.yaw_ratio_1s and ratio_175 <= criteria.yaw_ratio_175s
    applies = amplitude >= criteria.responsiveness_from * a - 1e-9
    resp = (disp >= criteria.displacement_min) if applies else None
    return SwdRunResult(float(amplitude), float(t_bos), float(t_cos), peak, float(t[kp]),
                        ratio_1, ratio_175, disp, bool(stable),
                        None if resp is None else bool(resp))


def series_passed(runs: list[SwdRunResult]) -> bool:
    """A series (or both series, counterclockwise and clockwise) passes when every run does
    (S5.2 applies to every run, S5.3 to runs at 5 A or more)."""
    if not runs:
        raise ValueError("no sine-with-dwell runs")
    return all(run.passed for run in runs)


# --- the whole procedure: SIS tests -> A -> sine-with-dwell series in both directions ----------

class RunFailed(Exception):
    """A run of the procedure that gave no result: the simulation failed (rollover,
    divergence: the run's ``failure`` in metrics.json) or its record cannot be evaluated.
    ``run_sis`` / ``run_swd`` raise it; ``run_procedure`` records it and goes on."""


@dataclass(frozen=True)
class SeriesRun:
    """One run of a series: ``direction`` (+1 counterclockwise first), ``multiple`` of A
    (the final run may not be a multiple), and its evaluation."""
    direction: int
    multiple: float
    result: SwdRunResult


@dataclass(frozen=True)
class SisFailure:
    """A slowly increasing steer test that gave no angle: its direction, repeat ``k``
    (0-based) and the cause."""
    direction: int
    k: int
    cause: str


_SIDE = {1: "counterclockwise", -1: "clockwise"}


@dataclass(frozen=True)
class ProcedureResult:
    """S7.6 tests (with their directions), A [rad], and the series runs in the order run.

    ``planned``: (direction, number of runs of the full series S7.9.3-4) per direction;
    ``sis_failures``: SIS tests that gave no angle (A is then NaN and no series is run);
    ``directions``: the directions of the series. A series' verdict (``verdict``) is "FAIL"
    when any of its runs failed, "incomplete" when fewer runs than planned were run (e.g.
    ``max_runs``) and none failed, else "pass".
    """
    sis: tuple[tuple[int, SisResult], ...]
    a: float
    runs: tuple[SeriesRun, ...]
    planned: tuple[tuple[int, int], ...] = ()
    sis_failures: tuple[SisFailure, ...] = ()
    directions: tuple[int, ...] = ()

    def _directions(self) -> tuple[int, ...]:
        if self.directions:
            return self.directions
        return tuple(sorted({r.direction for r in self.runs}, reverse=True))

    def verdict(self, direction: int | None = None) -> str:
        """"pass", "FAIL" or "incomplete" of one direction's series, or of all (``None``)."""
        if self.sis_failures or not math.isfinite(self.a):
            return "FAIL"                                  # no A: the procedure cannot pass
        if direction is None:
            v = [self.verdict(d) for d in self._directions()]
            return "FAIL" if "FAIL" in v else "incomplete" if "incomplete" in v or not v else "pass"
        runs = [r.result for r in self.runs if r.direction == direction]
        if not all(r.passed for r in runs):
            return "FAIL"
        planned = dict(self.planned).get(direction, len(runs))
        return "incomplete" if not runs or len(runs) < planned else "pass"

    def series_passed(self, direction: int | None = None) -> bool | None:
        """Pass of one direction's series, or of both (``None``): True / False, or None when
        the series is incomplete (no run failed, but not all of it was run)."""
        return {"pass": True, "FAIL": False, "incomplete": None}[self.verdict(direction)]

    def _series_info(self, d: int) -> dict:
        runs = [r.result for r in self.runs if r.direction == d]
        failed = [r.failure for r in runs if r.failure is not None]
        planned = dict(self.planned).get(d, len(runs))
        stopped = (f"stopped after a failed run: {failed[0]}" if failed and len(runs) < planned
                   else f"shortened to {len(runs)} of {planned} runs" if len(runs) < planned
                   else None)
        return {"result": self.verdict(d), "runs": len(runs), "planned": planned,
                "complete": len(runs) == planned, "stopped": stopped}

    def as_dict(self) -> dict:
        return {"a": {"value": self.a, "unit": "rad"},
                "a_deg": {"value": math.degrees(self.a), "unit": "deg"},
                "sis": [{"direction": d, "angle_deg": s.angle_deg, "slope": s.slope,
                         "samples": s.samples} for d, s in self.sis],
                "sis_failures": [{"direction": f.direction, "test": f.k + 1, "cause": f.cause}
                                 for f in self.sis_failures],
                "runs": [_run_row(r) for r in self.runs],
                "series": {str(d): self._series_info(d) for d in self._directions()},
                "series_passed": {str(d): self.series_passed(d) for d in self._directions()},
                "passed": self.series_passed(),
                "result": self.verdict()}

    def markdown(self, title: str) -> str:
        from vehsim.output import markdown_rows     # output imports Rerun: only when writing

        sis = ", ".join(f"{s.angle_deg:.1f} deg ({'left' if d > 0 else 'right'})"
                        for d, s in self.sis)
        head = f"# {title}: FMVSS 126 sine with dwell\n\n"
        if self.sis_failures or not math.isfinite(self.a):
            fails = "; ".join(f"{'left' if f.direction > 0 else 'right'} test {f.k + 1}: "
                              f"{f.cause}" for f in self.sis_failures)
            return (head + f"A could **not** be determined (S7.6.1): {fails or 'no test'}"
                    + (f" (valid tests: {sis})" if sis else "")
                    + ".\n\nNo sine-with-dwell series was run; overall **FAIL**.\n")
        series = []
        for d in self._directions():
            info = self._series_info(d)
            text = f"{_SIDE[d]} {info['result']}"
            if info["stopped"]:
                text += f" ({info['runs']} of {info['planned']} runs; {info['stopped']})"
            series.append(text)
        columns = [("direction", "dir"), ("multiple", "x A"), ("amplitude_deg", "SWA [deg]"),
                   ("yaw_ratio_1s", "ratio 1 s [%]"), ("yaw_ratio_1_75s", "ratio 1.75 s [%]"),
                   ("lateral_displacement", "displacement [m]"),
                   ("passed_stability", "stability"),
                   ("passed_responsiveness", "responsiveness"), ("passed", "run")]
        if any(r.result.failure for r in self.runs):
            columns.append(("failure", "failure"))
        overall = self.verdict()
        return (head
                + f"A = **{math.degrees(self.a):.1f} deg** (S7.6.1, from the slowly increasing "
                  f"steer tests: {sis}).\n\n"
                + "Series: " + ", ".join(series)
                + f"; overall **{overall}** (limits: yaw "
                  f"ratio <= 35 % at COS + 1 s, <= 20 % at COS + 1.75 s; displacement >= "
                  f"1.83 m at BOS + 1.07 s from 5 A"
                + ("; an incomplete series is not a pass" if overall == "incomplete" else "")
                + ").\n\n"
                + markdown_rows([_run_row(r) for r in self.runs], columns))


def _run_row(r: SeriesRun) -> dict:
    x = r.result
    return {"direction": r.direction, "multiple": round(r.multiple, 3),
            "amplitude_deg": math.degrees(x.amplitude), "yaw_ratio_1s": 100.0 * x.yaw_ratio_1s,
            "yaw_ratio_1_75s": 100.0 * x.yaw_ratio_175s,
            "lateral_displacement": x.lateral_displacement, "peak_yaw_rate": x.peak_yaw_rate,
            "passed_stability": x.passed_stability,
            "passed_responsiveness": x.passed_responsiveness, "passed": x.passed,
            "failure": x.failure}


def run_procedure(run_sis, run_swd, *, directions: tuple[int, ...] = (1, -1),
                  sis_directions: tuple[int, ...] = (1, -1), sis_repeats: int = 3,
                  max_runs: int | None = None) -> ProcedureResult:
    """S7.6 then S7.9: ``sis_repeats`` slowly increasing steer tests in each of
    ``sis_directions`` (``run_sis(direction, k) -> SisResult``; S7.6.1 averages six, three
    each way, whichever series are run), A from their mean (``amplitude_a``), then the
    amplitude series (``amplitude_series``) in each of ``directions``
    (``run_swd(amplitude [rad], direction, a [rad]) -> SwdRunResult``); ``max_runs`` (>= 1)
    shortens each series to its first runs (the result then says "incomplete"). Pure: the
    callables simulate.

    Failures (``RunFailed`` from a callable) are recorded, not raised: a failed SIS test is
    listed and the other tests still run, but without all tests there is no A and no series
    (verdict FAIL); a failed sine-with-dwell run (rollover, divergence, no evaluable record)
    is a FAIL of that run (``SwdRunResult.failed``) and of its series, and ends that
    direction's series (every larger amplitude is more severe); the other direction runs.
    """
    if sis_repeats < 1:
        raise ValueError(f"sis_repeats must be >= 1; got {sis_repeats}")
    if max_runs is not None and max_runs < 1:
        raise ValueError(f"max_runs must be >= 1 (or None: the whole series); got {max_runs}")
    sis, fails = [], []
    for d in sis_directions:
        for k in range(sis_repeats):
            try:
                sis.append((d, run_sis(d, k)))
            except RunFailed as exc:
                fails.append(SisFailure(d, k, str(exc)))
    if fails:
        return ProcedureResult(tuple(sis), float("nan"), (), (), tuple(fails), tuple(directions))
    a = amplitude_a([s for _, s in sis])
    series = amplitude_series(a)
    amps = series if max_runs is None else series[:max_runs]
    runs = []
    for d in directions:
        for amp in amps:
            try:
                res = run_swd(amp, d, a)
            except RunFailed as exc:
                res = SwdRunResult.failed(amp, str(exc))
            runs.append(SeriesRun(d, amp / a, res))
            if res.failure is not None:
                break
    return ProcedureResult(tuple(sis), a, tuple(runs), tuple((d, len(series)) for d in directions),
                           (), tuple(directions))
