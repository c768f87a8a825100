"""Studies over runs: ``vehsim sweep`` (a grid of scenario variants, and Monte Carlo samples of
any field, :mod:`vehsim.sampling`, in parallel on this machine or on Ray: :mod:`vehsim.backends`)
and ``vehsim compare`` (a metrics table and overlay plots of finished runs).

A run directory is what :func:`vehsim.run` writes: ``timeseries.parquet``, ``metrics.json``,
``run.rrd``. Both commands only read and write those, so they work on runs made by the CLI,
by scripts or by a sweep alike. Both also write ``study.rrd`` (:func:`write_study_rrd`): the
runs side by side in one Rerun recording (``rerun study.rrd``); a sweep's holds its first
:data:`MAX_STUDY_RUNS` runs.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from vehsim.backends import BackendOptions, Task, overrides, run_tasks
from vehsim.derived import beta_rate
from vehsim.errors import ConfigError
from vehsim.output import decimate, markdown_cell, markdown_table
from vehsim.rerun_log import write_study_recording
from vehsim.scenario import load_scenario

# Channels overlaid by `compare` (one panel each) and the x-y trajectory panel.
COMPARE_CHANNELS = (("yaw_rate", "yaw rate [rad/s]"), ("ay", "lateral acceleration [m/s^2]"),
                    ("beta", "sideslip [rad]"), ("speed", "speed [m/s]"),
                    ("steer_fl", "front-left road-wheel steer [rad]"), ("ax", "longitudinal acceleration [m/s^2]"))
# study.rrd's overlays: the key channels with the input (plotted in engineering units)
STUDY_OVERLAY = (("yaw_rate", "Yaw rate, and its reference dimmed"), ("ay", "Lateral acceleration"), ("beta", "Sideslip angle"),
                 ("driver.steering_wheel_angle", "Steering-wheel angle (driver)"), ("speed", "Speed"),
                 ("ax", "Longitudinal acceleration"))
STUDY_RRD = "study.rrd"
MAX_POINTS = 10000  # grid points of one sweep
STUDY_RATE_HZ = 200.0  # Hz, samples per second kept in study.rrd (as a run's rrd_rate_hz)
MAX_STUDY_RUNS = 50    # runs of a sweep in its study.rrd (the first ones; summary.csv has all)
# all that study.rrd shows of a run (write_study_recording): a sweep reads only these columns
STUDY_COLUMNS = tuple(dict.fromkeys(
    ["t", *(c for c, _ in COMPARE_CHANNELS + STUDY_OVERLAY), "yaw_rate_ref", "x", "y", "z", "roll", "pitch", "yaw",
     "beta", "beta_rate"]))
MAX_DISTRIBUTION_PLOTS = 12  # histograms in a Monte Carlo sweep's distributions.png


def _progress_bar(total: int, desc: str):
    """A sweep's tqdm bar, without tqdm's monitor thread: the local backend forks its workers
    while the bar exists, and a process should not fork with a thread running."""
    from tqdm import tqdm

    class Bar(tqdm):
        monitor_interval = 0

    return Bar(total=total, unit="run", desc=desc)


# ---- sweep ------------------------------------------------------------------------------------
def parse_grid(items: list[str], parse_value) -> dict[str, list[Any]]:
    """``["a.b=1,2", "c=x,y"]`` -> ``{"a.b": [1, 2], "c": ["x", "y"]}`` (values as TOML reads them)."""
    grid: dict[str, list[Any]] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError("--grid", item, item, "expected key.path=v1,v2,...")
        key, values = item.split("=", 1)
        grid[key.strip()] = [parse_value(v.strip()) for v in values.split(",") if v.strip()]
        if not grid[key.strip()]:
            raise ConfigError("--grid", key, values, "at least one value")
    return grid


def _label(point: dict[str, Any]) -> str:
    text = "_".join(f"{k.split('.')[-1]}-{v}" for k, v in point.items())
    return re.sub(r"[^A-Za-z0-9_.=-]+", "", text) or "run"


def sweep(scenario_path: Path, grid: dict[str, list[Any]], out_dir: Path, jobs: int = 1,
          progress: bool = True, samples: list[dict[str, Any]] | None = None, *,
          backend: str = "local", ray_address: str | None = None,
          fixed: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """Run every combination of the grid (one run directory each) and write the summary
    table ``summary.csv`` and ``summary.parquet`` in ``out_dir``. Returns the rows.
    ``samples``: Monte Carlo points (:func:`vehsim.sampling.draw_points`), each run at every
    grid point (the same draws at each: common random numbers); then ``summary_stats.csv``
    and ``distributions.png`` give the metrics' distributions over the ok runs, and a sample
    the scenario rejects is a failed row, not an error. ``fixed``: overrides of every point
    (``--set``; not columns of the summary). ``backend`` (``"local"`` or ``"ray"``),
    ``jobs`` (parallel processes or concurrent Ray tasks, 1 to ``backends.MAX_JOBS``) and
    ``ray_address``: where the runs execute (:mod:`vehsim.backends`); the rows are the same
    whichever. At most :data:`MAX_POINTS` points. ``study.rrd`` holds the first
    :data:`MAX_STUDY_RUNS` recorded runs (:func:`study_runs`); the summary has every row.
    Stopped by SIGINT / SIGTERM, the sweep writes the summary of the runs it finished, then
    raises."""
    options = BackendOptions(backend, jobs, ray_address)
    fixed = dict(fixed or {})
    size = math.prod(len(v) for v in grid.values()) * len(samples or [{}])
    if size > MAX_POINTS:
        raise ConfigError("vehsim sweep", "--grid", f"{size} points", f"at most {MAX_POINTS} points")
    options.check()
    # Validate every grid point before anything runs (bad input: a clear error, nothing lost).
    grid_points = [dict(zip(grid, values)) for values in itertools.product(*grid.values())]
    nominal = [Task(-1, str(scenario_path), g, "", fixed) for g in grid_points]
    for task in nominal:
        load_scenario(scenario_path, overrides(task))
    points = [g | s for g in grid_points for s in (samples or [{}])]
    out_dir.mkdir(parents=True, exist_ok=True)
    per_grid = len(samples or [{}])
    dirs = [str(out_dir / (f"{i:03d}_{_label(p)}" if not samples else
                           f"{i:04d}_{_label(grid_points[i // per_grid]) if grid else 'sample'}"))
            for i, p in enumerate(points)]
    tasks = [Task(i, str(scenario_path), p, d, fixed) for i, (p, d) in enumerate(zip(points, dirs))]
    rows: list[dict[str, Any] | None] = [None] * len(points)
    bar = _progress_bar(len(points), f"sweep {scenario_path.stem}") if progress else None

    def on_row(i: int, row: dict[str, Any]) -> None:
        rows[i] = row | {"run_dir": dirs[i]}
        if bar is not None:
            bar.update()

    try:
        run_tasks(tasks, options, on_row, warm=nominal[0])   # the first grid point, validated
    except BaseException:   # Ctrl-C, or a backend that stopped: keep the rows there are
        _write_summary(out_dir, [r for r in rows if r is not None], bool(samples))
        raise
    finally:
        if bar is not None:
            bar.close()
    done = [r for r in rows if r is not None]
    _write_summary(out_dir, done, bool(samples))
    recorded = study_runs(done)
    if recorded:
        write_study_rrd(recorded, out_dir / STUDY_RRD, columns=STUDY_COLUMNS)
    return done


def study_runs(rows: list[dict[str, Any]]) -> list[Path]:
    """The run directories of a sweep's ``study.rrd``: the first :data:`MAX_STUDY_RUNS` (in
    point order) that recorded a ``timeseries.parquet``. A viewer of a thousand overlaid runs
    shows nothing, and every run costs the writer ~0.1 s and the file ~1 MB."""
    recorded = (Path(r["run_dir"]) for r in rows if (Path(r["run_dir"]) / "timeseries.parquet").is_file())
    return list(itertools.islice(recorded, MAX_STUDY_RUNS))


def _write_summary(out_dir: Path, rows: list[dict[str, Any]], monte_carlo: bool) -> None:
    if not rows:
        return
    _write_table(out_dir / "summary", rows)
    if monte_carlo:
        _write_distributions(out_dir, rows)


def _write_distributions(out_dir: Path, rows: list[dict[str, Any]]) -> None:
    """``summary_stats.csv`` (each metric's distribution over the ok runs, and the failed
    count) and ``distributions.png`` (histograms of the metrics that vary, first
    :data:`MAX_DISTRIBUTION_PLOTS`)."""
    from vehsim.sampling import distribution_stats

    stats = distribution_stats(rows)
    failed = sum(r.get("status") != "ok" for r in rows)
    with (out_dir / "summary_stats.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["metric", "n", "mean", "sd", "min", "p5", "p50", "p95", "max"])
        w.writeheader()
        w.writerows(stats)
        w.writerow({"metric": "failed samples", "n": failed})
    ok = [r for r in rows if r.get("status") == "ok"]
    # what the samples change: not the wall-clock timings, not round-off around zero, and a
    # metric once (the four wheels' equal chattering of an equal torque split is one panel)
    varying, seen = [], set()
    for s in stats:
        if s["metric"].startswith("ecu_") or not s["max"] - s["min"] > 1e-6 * max(abs(s["max"]), abs(s["min"]), 1e-3):
            continue
        values = tuple(r.get(s["metric"]) for r in ok)
        if values not in seen:
            seen.add(values)
            varying.append(s)
    varying = varying[:MAX_DISTRIBUTION_PLOTS]
    if not varying:
        return
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = 3 if len(varying) > 2 else len(varying)
    nrows = -(-len(varying) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.0 * nrows), squeeze=False)
    for ax, s in zip(axes.flat, varying):
        x = [r[s["metric"]] for r in ok if isinstance(r.get(s["metric"]), (int, float))]
        ax.hist(x, bins=min(30, max(5, len(x) // 10)), color="tab:blue", alpha=0.8)
        ax.axvline(s["p50"], color="black", lw=1.0)
        ax.set_title(s["metric"], fontsize=9)
        ax.set_ylabel("runs")
    for ax in list(axes.flat)[len(varying):]:
        ax.axis("off")
    fig.suptitle(f"{len(ok)} ok runs, {len(rows) - len(ok)} failed; line: median", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_dir / "distributions.png", dpi=110)
    plt.close(fig)


def _write_table(stem: Path, rows: list[dict[str, Any]]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns: list[str] = []
    for r in rows:
        columns += [k for k in r if k not in columns]
    with stem.with_suffix(".csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        w.writerows(rows)
    table = {c: [r.get(c) for r in rows] for c in columns}
    # Parquet needs one type per column: numbers stay numbers, anything mixed becomes text.
    for c, values in table.items():
        if not all(v is None or isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            table[c] = [None if v is None else str(v) for v in values]
    pq.write_table(pa.table(table), stem.with_suffix(".parquet"))


# ---- compare ----------------------------------------------------------------------------------
def load_run(run_dir: Path, columns=None) -> tuple[dict, dict[str, np.ndarray]]:
    """metrics.json and the channels of a run directory (``columns``: only those of them
    that it has)."""
    import pyarrow.parquet as pq

    run_dir = Path(run_dir)
    metrics_path, parquet_path = run_dir / "metrics.json", run_dir / "timeseries.parquet"
    for p in (metrics_path, parquet_path):
        if not p.is_file():
            raise ConfigError(run_dir, "<run directory>", str(p), "a run directory written by vehsim run")
    metrics = json.loads(metrics_path.read_text())
    if columns is not None:
        names = set(pq.read_schema(parquet_path).names)
        columns = [c for c in columns if c in names]
    table = pq.read_table(parquet_path, columns=columns)
    return metrics, {name: table.column(name).to_numpy() for name in table.column_names}


def metrics_table(runs: list[tuple[str, dict]]) -> tuple[list[str], list[list[str]]]:
    """Header and rows: one row per metric, one column per run."""
    keys: list[str] = []
    for _, m in runs:
        keys += [k for k in m["metrics"] if k not in keys]
    header = ["metric"] + [name for name, _ in runs]
    rows = [["status"] + [m["status"] for _, m in runs]]
    for key in keys:
        unit = next(m["metrics"][key]["unit"] for _, m in runs if key in m["metrics"])
        cells = [markdown_cell(m["metrics"].get(key, {}).get("value")) for _, m in runs]
        rows.append([f"{key} [{unit}]"] + cells)
    return header, rows


def compare(run_dirs: list[Path], out_dir: Path) -> tuple[str, list[Path]]:
    """Metrics table (returned as text, written as compare.md) and overlay PNGs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [Path(d).name or str(d) for d in run_dirs]
    loaded = [load_run(Path(d)) for d in run_dirs]
    header, rows = metrics_table([(n, m) for n, (m, _) in zip(names, loaded)])
    out_dir.mkdir(parents=True, exist_ok=True)
    md = markdown_table(header, rows)
    (out_dir / "compare.md").write_text("# Run comparison\n\n" + md)
    write_study_rrd([Path(d) for d in run_dirs], out_dir / STUDY_RRD, loaded=loaded)

    fig, axes = plt.subplots(3, 2, figsize=(12, 10), sharex=True)
    for ax, (channel, label) in zip(axes.flat, COMPARE_CHANNELS):
        for name, (_, ch) in zip(names, loaded):
            if channel in ch:
                ax.plot(ch["t"], ch[channel], label=name)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    paths = [out_dir / "compare_channels.png"]
    fig.savefig(paths[0], dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(12, 4))
    for name, (_, ch) in zip(names, loaded):
        ax.plot(ch["x"], ch["y"], label=name)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(out_dir / "compare_trajectory.png")
    fig.savefig(paths[1], dpi=100)
    plt.close(fig)
    estimates = _estimates_png(names, loaded, out_dir / "compare_estimates.png")
    return md, paths + ([estimates] if estimates else [])


MAX_ESTIMATE_PLOTS = 8


def _estimates_png(names, loaded, path: Path) -> Path | None:
    """Every ECU estimate against its truth (``vehsim.channels.estimate_truth_pairs``), one
    subplot per truth channel (the first MAX_ESTIMATE_PLOTS), the truth in black; None when
    no run has an estimate with a recorded truth."""
    import matplotlib.pyplot as plt

    from vehsim.channels import estimate_truth_pairs

    by_truth: dict[str, list[tuple[str, str]]] = {}
    for name, (_, ch) in zip(names, loaded):
        for est, truth in estimate_truth_pairs(ch):
            if truth in ch:
                by_truth.setdefault(truth, []).append((name, est))
    truths = list(by_truth)[:MAX_ESTIMATE_PLOTS]
    if not truths:
        return None
    cols = 2 if len(truths) > 1 else 1
    rows = -(-len(truths) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(12, 2.8 * rows), sharex=True, squeeze=False)
    for ax, truth in zip(axes.flat, truths):
        first = next(ch for n, (_, ch) in zip(names, loaded) if truth in ch)
        ax.plot(first["t"], first[truth], color="black", lw=2.0, label=f"{truth} (truth)")
        for name, est in by_truth[truth]:
            ch = loaded[names.index(name)][1]
            ax.plot(ch["t"], ch[est], lw=1.0, label=est if len(names) == 1 else f"{name}: {est}")
        ax.set_ylabel(truth)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    for ax in list(axes.flat)[len(truths):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ---- side by side in Rerun ------------------------------------------------------------------
def _unique_labels(run_dirs: list[Path]) -> list[str]:
    """Run directory names, made unique with the parent's name (then an index) where they clash."""
    names = [d.name or str(d) for d in run_dirs]
    out = [f"{d.parent.name}_{n}" if names.count(n) > 1 else n for d, n in zip(run_dirs, names)]
    return [f"{n}_{i}" if out.count(n) > 1 else n for i, n in enumerate(out)]


def _scene(metrics: dict):
    """The drawn car, road patches and cone course of a study, from its first run's scenario
    file (a sweep's points share them); the default car and no road when it cannot be loaded."""
    from vehsim.api import _car, _course
    from vehsim.model import corner_geometry
    from vehsim.rerun_log.study import DEFAULT_CAR
    try:
        sc = load_scenario(metrics["scenario_file"])
        geo = corner_geometry(sc.vehicle, sc.tyre)
        track = sc.track()
        pts = track.cones if track.cones is not None and len(track.cones) else (
            track.path if track.path is not None else np.zeros((1, 2)))
        pts = np.asarray(pts)[:, :2]
        extent = (float(pts[:, 0].min()) - 60, float(pts[:, 0].max()) + 200, float(pts[:, 1].min()) - 40,
                  float(pts[:, 1].max()) + 40)
        return _car(geo, sc.vehicle), sc.road.display_patches(extent), _course(sc, track, {})
    except (ConfigError, OSError, KeyError, TypeError, ValueError):   # moved or renamed: draw the runs alone
        return DEFAULT_CAR, [], None


def write_study_rrd(run_dirs: list[Path], path: Path, *, rate_hz: float = STUDY_RATE_HZ,
                    loaded: list[tuple[dict, dict[str, np.ndarray]]] | None = None,
                    columns=None) -> Path:
    """One Rerun recording with every run of a study side by side (``runs/<label>/...``, label =
    run directory name): their key channels and the steering input (``STUDY_OVERLAY``, the yaw
    rate with each run's reference) overlaid, one view each, every car on the first run's road
    and course (an overview and a camera following the first run), and every beta-beta_rate
    trajectory in one phase plane. ``loaded``: the runs' (metrics, channels) when already read; else ``columns``:
    the channels to read (:data:`STUDY_COLUMNS`: all it shows; default every one). Runs
    without samples are left out. Open with ``rerun study.rrd``."""
    run_dirs = [Path(d) for d in run_dirs]
    loaded = loaded if loaded is not None else [load_run(d, columns) for d in run_dirs]
    runs = []
    for label, (_, ch) in zip(_unique_labels(run_dirs), loaded):
        if ch["t"].size == 0:
            continue
        if "beta_rate" not in ch:  # a run recorded before beta_rate was a channel
            ch = ch | {"beta_rate": beta_rate(ch["t"], ch["beta"])}
        runs.append((label, decimate(ch, rate_hz)))
    car, patches, course = _scene(loaded[0][0]) if loaded else _scene({})
    return write_study_recording(path, runs, STUDY_OVERLAY, car=car, road_patches=patches, course=course,
                                 recording_name=f"vehsim study: {', '.join(label for label, _ in runs)}"[:200])
