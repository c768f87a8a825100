"""The public Python API: load a scenario, run it, get channels, metrics and output paths.

    import vehsim
    res = vehsim.run(vehsim.load_scenario("scenarios/step_steer.toml", speed_kph=80), out="runs/x")
    res["yaw_rate"], res.metrics["max_abs_ay"], res.paths["parquet"]
"""

from __future__ import annotations

import math
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from vehsim import metrics as mx
from vehsim.derived import derived_channels, phase_band
from vehsim.interrupt import RunInterrupted, guarded
from vehsim.manoeuvres.evaluate import manoeuvre_metrics
from vehsim.metrics import run_metrics
from vehsim.model import corner_geometry
from vehsim.output import (package_versions, recording_rate, write_metrics, write_parquet,
                           write_recording)
from vehsim.recording import ColumnStore
from vehsim.run_dir import RunDir, open_run_dir
from vehsim.scenario import Scenario
from vehsim.sim import RunResult, simulate
from vehsim.tyre.models import handling_warning
from vehsim.vehicle import WHEELS


def ecu_metrics(timing: dict[str, dict]) -> dict[str, dict]:
    """Mean and largest compute time per update [us] of each ECU plug-in, and the largest as a
    share of its period (above 1: it would miss its deadline on this machine)."""
    out = {}
    for pid, t in timing.items():
        out[f"ecu_{pid}_compute_us_mean"] = {"value": t["compute_us_mean"], "unit": "us"}
        out[f"ecu_{pid}_compute_us_max"] = {"value": t["compute_us_max"], "unit": "us"}
        out[f"ecu_{pid}_budget_used_max"] = {"value": t["compute_us_max"] * 1e-6 * t["rate_hz"], "unit": "-"}
    return out


def run(scenario: Scenario, out: str | Path | None = None, *, progress: bool = False,
        stability_band: mx.PhasePlaneBand | mx.PhasePlaneTable | None = None,
        record: str = "auto", ecu: str = "inprocess", ecu_options=None) -> RunResult:
    """Simulate ``scenario``; with ``out``, write timeseries.parquet, metrics.json and run.rrd there.

    The derived channels (``yaw_rate_ref``, ``beta_rate``; :mod:`vehsim.derived`) are added to
    the recorded ones. ``stability_band``: the seed 000 eq 32 beta-betadot region (a fixed band or
    a table over vx, delta_f, mu; default: the scenario's ``[stability_band]``); with it the metrics get the phase-plane excursion and run.rrd
    draws the band's boundary in the phase plane. ``record``: keep the channels in memory or
    stream them to disk (``"auto"``: disk for a long run; :mod:`vehsim.recording`). ``ecu``:
    where the ECU stack runs: ``"inprocess"`` (default), ``"udp"`` (a child process serving it
    over UDP on 127.0.0.1) or ``"udp://127.0.0.1:PORT"`` (a running ``vehsim ecu-serve``);
    ``ecu_options``: a :class:`vehsim.ecu_remote.RemoteOptions` (timeouts, real time). With a
    link model or over UDP, metrics.json gets an ``ecu_link`` section (:mod:`vehsim.link_model`).

    A failed run (divergence, plug-in error) still returns and writes everything it recorded;
    ``result.status`` is then ``"failed"`` and ``result.failure`` holds the time and cause.
    ``out`` is checked and locked before the simulation (:mod:`vehsim.run_dir`: a path that
    cannot take the outputs is a ConfigError at once). SIGINT / SIGTERM end the run as failed;
    its outputs are written, then :class:`vehsim.interrupt.RunInterrupted` is raised.
    """
    run_dir = open_run_dir(out) if out is not None else None
    try:
        with guarded() as interrupt:
            result = simulate(scenario, progress=progress, record=record,
                              store_dir=None if run_dir is None else run_dir.path, ecu=ecu,
                              ecu_options=ecu_options)
            band = _evaluate(scenario, result, stability_band)
            if run_dir is not None:
                write_outputs(result, run_dir, band)
    finally:
        if run_dir is not None:
            run_dir.close()
    if interrupt.signum:
        raise RunInterrupted(interrupt.signum, result)
    return result


def _evaluate(scenario: Scenario, result: RunResult, stability_band):
    """Add the derived channels and the metrics to ``result``; returns the phase-plane band
    per sample (or None), for the recording."""
    result.channels |= derived_channels(scenario, result.channels)
    stability_band = stability_band if stability_band is not None else scenario.stability_band()
    band = None if stability_band is None else phase_band(stability_band, scenario, result.channels)
    f = scenario.file
    sim_time = result.channels["t"].size * f.plant.dt
    info = {
        "scenario": scenario.name,
        "scenario_file": scenario.source,
        "vehicle": scenario.vehicle.name,
        "tyre": scenario.tyre.name,
        "tyre_model": scenario.tyre_model.name,
        "road": scenario.road.name,
        "seed": f.seed,
        "versions": package_versions(),
        "status": result.status,
        "failure": result.failure,
        "wall_time": {"value": result.wall_time, "unit": "s"},
        "simulated_time": {"value": sim_time, "unit": "s"},
        "real_time_factor": {"value": sim_time / result.wall_time if result.wall_time > 0 else 0.0, "unit": "-"},
    }
    extra, track_info, _ = manoeuvre_metrics(scenario, result.channels, result.ok)
    man_info = extra.pop("_manoeuvre_info", None)
    result.metrics = info | {"metrics": run_metrics(result.channels) | extra | ecu_metrics(result.ecu_timing)}
    result.metrics["ecu"] = {"calibration": dict(scenario.calibration.sources),
                             "stack": scenario.stack.describe(), "compute": result.ecu_timing}
    if result.link:
        result.metrics["ecu_link"] = result.link      # model, counts, round-trip times [us]
    if band is not None:
        excess = mx.band_excess(*band, result.channels["beta"], result.channels["beta_rate"])
        result.metrics["metrics"] |= mx.phase_plane_excursion(result.channels["t"], excess)
    if track_info is not None:
        result.metrics["track"] = track_info          # cone hits with times, pass/fail
    if f.manoeuvre.kind != "none":
        result.metrics["manoeuvre"] = man_info
    warning = handling_warning(scenario.tyre_model.name, _steered(result.channels))
    if warning:
        result.metrics["warnings"] = [warning]
        warnings.warn(f"{scenario.name}: {warning}", UserWarning, stacklevel=3)
    return band


def _steered(channels) -> bool:
    """Whether the road wheels were steered (by more than 0.5 deg): a handling run."""
    return any(np.abs(channels[f"steer_{w}"]).max(initial=0.0) > math.radians(0.5) for w in WHEELS)


def _car(geo, vehicle):
    from vehsim.rerun_log import car_geometry   # Rerun (0.5 s of import): only when writing run.rrd
    return car_geometry(geo, vehicle)


def _course(scenario: Scenario, track, metrics: dict):
    """The cone course drawn in run.rrd: the cones, each gate's lane lines and the hits."""
    from vehsim.rerun_log.scene import Course
    if track.cones is None or not len(track.cones):
        return None
    lay = scenario.track_layout()
    lanes = () if lay is None else tuple(np.array([[g.x_start, y], [g.x_end, y]])
                                         for g in lay.gates for y in (g.y_left, g.y_right))
    hits = tuple((h["cone"], h["t"]) for h in (metrics.get("track") or {}).get("cone_hits", []))
    return Course(np.asarray(track.cones, dtype=float), 0.1 if lay is None else lay.cone_radius, lanes, hits)


def _write_run_rrd(result: RunResult, path: Path, band) -> None:
    """run.rrd of ``result``: the car, road, course, every channel, the result panel and events."""
    scenario = result.scenario
    f = scenario.file
    geo = corner_geometry(scenario.vehicle, scenario.tyre)
    track = scenario.track()
    write_recording(
        path, result.channels, _car(geo, scenario.vehicle), scenario.road, f.output.rrd_rate_hz, scenario.name,
        extra_paths={} if track.path is None else {"reference_path": track.path},
        course=_course(scenario, track, result.metrics), phase_band=band, units=result.units,
        metrics=result.metrics, page=f.output.review, faults=[(x.time, x.wheel, x.eta) for x in scenario.faults])


def write_outputs(result: RunResult, out: Path | RunDir, band=None) -> None:
    """Write ``result`` into the run directory ``out`` (as the scenario's ``[output]`` says):
    timeseries.parquet, ecu_timing.parquet, run.rrd (``band``: the phase-plane band per
    sample; the cones hit, with their times, are read from the metrics),
    metrics.json; their paths go to ``result.paths``. All under temporary names first, then renamed together
    (:mod:`vehsim.run_dir`); metrics.json lists them."""
    if not isinstance(out, RunDir):
        with open_run_dir(out) as run_dir:
            return write_outputs(result, run_dir, band)
    scenario = result.scenario
    f = scenario.file
    keys = {}
    # run.rrd is written on a thread of its own while the Parquet files are written: pyarrow
    # writes without the GIL, so the recording costs the run only what it does not overlap.
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="run.rrd") as pool:
        rrd = None
        if f.output.rrd and result.channels["t"].size:    # a run that never started has nothing to show
            rrd = pool.submit(_write_run_rrd, result, out.staging("run.rrd"), band)
        if f.output.parquet:
            # Wall-clock compute times go to a file of their own: timeseries.parquet stays
            # identical between runs of the same scenario and seed.
            timing = [k for k in result.channels if k.startswith("ecu.")]
            series = [k for k in result.channels if not k.startswith("ecu.")]
            meta = {"scenario": scenario.name, "status": result.status}
            write_parquet(out.staging("timeseries.parquet"), result.channels, meta, series)
            keys["timeseries.parquet"] = "parquet"
            if timing:
                write_parquet(out.staging("ecu_timing.parquet"), result.channels, meta, ["t", *timing])
                keys["ecu_timing.parquet"] = "timing"
        if rrd is not None:
            rrd.result()                                  # re-raises the writer's error here
            keys["run.rrd"] = "rrd"
            result.metrics["rrd_rate_hz"] = {"value": recording_rate(result.channels["t"], f.output.rrd_rate_hz),
                                             "unit": "Hz"}
    result.metrics["outputs"] = sorted(keys) + ["metrics.json"]
    write_metrics(out.staging("metrics.json"), result.metrics)
    keys["metrics.json"] = "metrics"
    for name, path in out.commit().items():
        result.paths[keys[name]] = path
    if isinstance(result.channels, ColumnStore) and "parquet" in result.paths:
        result.channels.move_to_parquet(result.paths["parquet"])    # the column files can go
