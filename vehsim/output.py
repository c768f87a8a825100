"""Writers of a run directory: timeseries.parquet, metrics.json, run.rrd."""

from __future__ import annotations

import functools
import json
import math
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from vehsim.rerun_log import CarGeometry


PACKAGES = ("vehsim", "mujoco", "numpy", "scipy", "numba", "pyarrow", "rerun-sdk")


def package_versions() -> dict[str, str]:
    """The versions of Python and the packages a run depends on (read once per process)."""
    return dict(_package_versions())


@functools.lru_cache(maxsize=1)
def _package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


ROWS_PER_GROUP = 1 << 20    # Parquet row group [rows] of a record in memory
DISK_ROWS_PER_GROUP = 1 << 16   # ... of a record on disk (a long run: bounded memory while writing)


def write_parquet(path: Path, channels, metadata: dict[str, str], names=None) -> Path:
    """Write ``names`` (default: all) of ``channels`` (name -> 1-D array, or a
    :class:`vehsim.recording.ColumnStore`) to ``path``; a long record row group by row
    group, so only one group is in memory."""
    import pyarrow as pa    # heavy (0.3 s): loaded only when Parquet is written
    import pyarrow.parquet as pq

    names = list(channels) if names is None else list(names)
    meta = {k.encode(): v.encode() for k, v in metadata.items()}
    n = len(channels[names[0]]) if names else 0
    group = ROWS_PER_GROUP if isinstance(channels, dict) else DISK_ROWS_PER_GROUP
    if n <= group:
        table = pa.table({k: channels[k] for k in names}).replace_schema_metadata(meta)
        pq.write_table(table, path, compression="zstd")
        return path
    writer = None
    for lo in range(0, n, group):
        hi = min(lo + group, n)
        # a fresh slice per column: a disk-backed column is mapped only while it is copied
        table = pa.table({k: np.array(channels[k][lo:hi]) for k in names}).replace_schema_metadata(meta)
        if writer is None:
            writer = pq.ParquetWriter(path, table.schema, compression="zstd")
        writer.write_table(table)
    writer.close()
    return path


def write_metrics(path: Path, metrics: dict) -> Path:
    path.write_text(json.dumps(metrics, indent=2, allow_nan=True) + "\n")
    return path


def markdown_cell(v) -> str:
    """A value as a Markdown table cell: floats to 4 digits, booleans as pass / FAIL, None and
    NaN as -, "|" in text escaped (it would split the cell)."""
    if isinstance(v, bool):
        return "pass" if v else "FAIL"
    if isinstance(v, float):
        return "-" if math.isnan(v) else f"{v:.4g}"
    return "-" if v is None else str(v).replace("|", "\\|")


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A Markdown table of already formatted cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def markdown_rows(rows: list[dict], columns: list[tuple[str, str]]) -> str:
    """A Markdown table of ``rows`` (dicts) with (key, header) ``columns``, cells as
    :func:`markdown_cell` formats them."""
    return markdown_table([h for _, h in columns], [[markdown_cell(r.get(k)) for k, _ in columns] for r in rows])


def decimation_step(t: np.ndarray, rate_hz: float) -> int:
    """Every how many samples to keep for ``rate_hz`` (1 kHz data is more than a viewer needs)."""
    if t.size < 2:
        return 1
    return max(int(round(1.0 / (rate_hz * (t[1] - t[0])))), 1)


def decimate(channels: dict[str, np.ndarray], rate_hz: float) -> dict[str, np.ndarray]:
    """Every channel at about ``rate_hz`` (plain subsampling of the recorded samples)."""
    step = decimation_step(channels["t"], rate_hz)
    return {k: np.array(channels[k][::step]) for k in channels}    # copies: no view keeps a long record mapped


MAX_RECORDING_SAMPLES = 60_000   # per channel in run.rrd; a longer run gets a lower rate


def recording_rate(t: np.ndarray, rate_hz: float) -> float:
    """The sample rate [Hz] of run.rrd: ``rate_hz``, lowered for a run so long that it would
    have more than ``MAX_RECORDING_SAMPLES`` (the viewer's memory and the writer's grow with
    the samples; timeseries.parquet keeps every step)."""
    duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    return min(rate_hz, MAX_RECORDING_SAMPLES / duration) if duration > 0 else rate_hz


def write_recording(path: Path, channels: dict[str, np.ndarray], car: CarGeometry, road,
                    rate_hz: float, name: str, *, extra_paths: dict | None = None,
                    course=None, phase_band=None, units: dict | None = None, metrics: dict | None = None,
                    page: str = "auto", faults=()) -> Path:
    """run.rrd, decimated to ``rate_hz``: optional reference paths (name -> (N, 2)), the cone
    course (:class:`vehsim.rerun_log.scene.Course`), the phase-plane band (A, B1, B2) per
    sample, the metrics (result panel, events), the page it opens on and the motor faults."""
    from vehsim.rerun_log import write_rrd     # Rerun: imported when a recording is written

    t = channels["t"]
    rate_hz = recording_rate(t, rate_hz)
    step = decimation_step(t, rate_hz)
    sub = decimate(channels, rate_hz)
    if phase_band is not None:
        phase_band = tuple(np.asarray(v)[::step] for v in phase_band)
    x, y = channels["x"], channels["y"]
    margin = 30.0
    extent = (float(x.min()) - margin, float(x.max()) + margin, float(y.min()) - margin, float(y.max()) + margin) \
        if t.size else (-50.0, 50.0, -50.0, 50.0)
    return write_rrd(path, sub, car, road.display_patches(extent), recording_name=name,
                     extra_paths=extra_paths or {}, course=course, phase_band=phase_band, units=units,
                     metrics=metrics, page=page, faults=faults)
