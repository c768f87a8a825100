"""Highest passing entry speed of a cone course (ISO 3888-2 test result) by bisection.

ISO 3888-2: the vehicle enters section 1 at the test speed with the accelerator released at
the entry; a run is valid ("passed") when no cone is displaced; the result is the highest
entry speed of a passing run. Here: each tried speed sets the scenario's initial and driver
hold speed (``speed_kph``); the result names both that commanded speed and the measured entry
speed (CG speed at the entry of section 1). ASSUMPTION (bisection): runs pass below and fail
above a single threshold within [lo, hi]; the table of tried speeds shows when they do not.
Speeds in km/h throughout (as the scenario's ``speed_kph``): the bisection
(``iso3888.highest_passing_speed``, unit-agnostic) runs on km/h, so the speeds tried are
exactly the midpoints of the bounds the user gave, and are printed to 0.01 km/h everywhere.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from vehsim.errors import ConfigError
from vehsim.manoeuvres.iso3888 import highest_passing_speed
from vehsim.manoeuvres.procedure import markdown_table, run_variant, write_summary
from vehsim.scenario import load_scenario


@dataclass(frozen=True)
class SpeedRun:
    """One tried speed: commanded ``speed_kph``, pass/fail, cone hits, measured entry speed
    [km/h], run status and directory."""
    speed_kph: float
    passed: bool
    cone_hits: int
    entry_speed_kph: float
    status: str
    run_dir: str | None


@dataclass(frozen=True)
class SpeedSearchReport:
    """``speed_kph``: highest passing commanded speed (NaN if ``lo`` fails); its measured
    ``entry_speed_kph``; every run in the order tried; the search bounds and tolerance."""
    speed_kph: float
    entry_speed_kph: float
    runs: tuple[SpeedRun, ...]
    lo_kph: float
    hi_kph: float
    tol_kph: float

    def as_dict(self) -> dict:
        return {"highest_passing_speed": {"value": self.speed_kph, "unit": "km/h"},
                "highest_passing_entry_speed": {"value": self.entry_speed_kph, "unit": "km/h"},
                "bounds": {"lo": self.lo_kph, "hi": self.hi_kph, "tol": self.tol_kph,
                           "unit": "km/h"},
                "runs": [r.__dict__ for r in self.runs]}

    def markdown(self, title: str) -> str:
        rows = [r.__dict__ | {k: f"{r.__dict__[k]:.2f}" for k in ("speed_kph", "entry_speed_kph")}
                for r in sorted(self.runs, key=lambda r: r.speed_kph)]
        return (f"# {title}: highest passing entry speed\n\n"
                f"Bisection in [{self.lo_kph:g}, {self.hi_kph:g}] km/h to {self.tol_kph:g} km/h: "
                f"highest passing speed **{self.speed_kph:.2f} km/h** (measured entry speed "
                f"{self.entry_speed_kph:.2f} km/h).\n\n"
                + markdown_table(rows, [("speed_kph", "speed [km/h]"), ("passed", "result"),
                                        ("cone_hits", "cone hits"),
                                        ("entry_speed_kph", "entry speed [km/h]"),
                                        ("status", "status"), ("run_dir", "run")]))


def search(run: Callable[[float], SpeedRun], lo_kph: float, hi_kph: float,
           tol_kph: float) -> SpeedSearchReport:
    """Bisection in km/h on ``run(speed_kph) -> SpeedRun`` (pure: no simulation here)."""
    runs: dict[float, SpeedRun] = {}

    def passed(v: float) -> bool:           # km/h: no round trip through m/s
        r = run(v)
        runs[v] = r
        return r.passed

    res = highest_passing_speed(passed, lo_kph, hi_kph, tol_kph)
    best = runs.get(res.speed)
    return SpeedSearchReport(res.speed,
                             best.entry_speed_kph if best else float("nan"),
                             tuple(runs[v] for v, _ in res.tried), lo_kph, hi_kph, tol_kph)


CONE_COURSES = ("iso3888_1", "iso3888_2")


def check_cone_course(scenario) -> None:
    """ConfigError unless ``scenario`` has a cone course (``track.kind`` iso3888_1 / iso3888_2):
    the speed search judges a run by its cone hits."""
    kind = scenario.file.track.kind
    if kind not in CONE_COURSES:
        raise ConfigError(scenario.source, "track.kind", kind,
                          f"the speed search needs a cone course: allowed "
                          f"{' / '.join(CONE_COURSES)}")


def course_duration(scenario, speed_kph: float, margin: float = 15.0, slack: float = 1.15) -> float:
    """Run time [s] to ``margin`` m past the course exit from the initial x at ``speed_kph``,
    times ``slack`` for the speed lost coasting after the throttle is released."""
    check_cone_course(scenario)
    lay = scenario.track_layout()
    distance = lay.x_end + margin - scenario.file.initial.x
    return slack * distance / (speed_kph / 3.6)


def search_entry_speed(path: str | Path, lo_kph: float, hi_kph: float, tol_kph: float,
                       out: Path | None, overrides: dict | None = None,
                       progress: Callable[[SpeedRun], None] | None = None) -> SpeedSearchReport:
    """Run the bisection on scenario ``path``, one run directory ``out/v<speed>kph`` each,
    and ``summary.json`` / ``summary.md`` in ``out`` (nothing written for ``out=None``)."""
    overrides = dict(overrides or {})
    base = load_scenario(path, overrides)
    check_cone_course(base)                     # bad input: before anything runs

    def run(speed_kph: float) -> SpeedRun:
        d = None if out is None else out / f"v{speed_kph:06.2f}kph"
        res = run_variant(path, d, overrides | {"speed_kph": speed_kph,
                                                "duration": course_duration(base, speed_kph)})
        m = res.metrics["metrics"]
        r = SpeedRun(float(speed_kph), bool(res.ok and m["track_passed"]["value"] == 1.0),
                     int(m["cone_hits"]["value"]), 3.6 * float(m["entry_speed"]["value"]),
                     res.status, None if d is None else str(d))
        if progress is not None:
            progress(r)
        return r

    report = search(run, lo_kph, hi_kph, tol_kph)
    if out is not None:
        write_summary(out, {"scenario": str(path)} | report.as_dict(), report.markdown(base.name))
    return report
