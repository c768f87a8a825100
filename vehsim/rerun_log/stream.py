"""What every recording writes with: a RecordingStream of its own per file, the ``time``
timeline, escaped entity paths and the checked channel arrays."""

from __future__ import annotations

import contextlib
import uuid
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

TIMELINE = "time"


def entity_part(name: str) -> str:
    return rr.escape_entity_path_part(name)


@contextlib.contextmanager
def recording(path: Path, blueprint: rrb.Blueprint, application_id: str, recording_name: str):
    """A RecordingStream of its own writing to ``path`` with ``blueprint`` as the default: the
    file sink exists before any data is logged, and disconnect() (also on error) drops it,
    which writes the rrd footer and closes the file."""
    rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
    rec.save(path, default_blueprint=blueprint)
    try:
        rr.send_recording_name(recording_name, recording=rec)
        yield rec
        rec.flush()
    finally:
        rec.disconnect()


def time_column(t: np.ndarray) -> rr.TimeColumn:
    # Integer nanoseconds, rounded: float seconds * 1e9 would truncate 0.003 s to 2 999 999 ns.
    return rr.TimeColumn(TIMELINE, duration=np.rint(t * 1e9).astype(np.int64).astype("timedelta64[ns]"))


def validate_channels(channels: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    if "t" not in channels:
        raise ValueError("channels must contain 't' (time, s)")
    out: dict[str, np.ndarray] = {}
    n = None
    for name, values in channels.items():
        a = np.asarray(values, dtype=np.float64)
        if a.ndim != 1:
            raise ValueError(f"channel {name!r} must be 1D, got shape {a.shape}")
        if n is None:
            n = a.shape[0]
        elif a.shape[0] != n:
            raise ValueError(f"channel {name!r} has {a.shape[0]} samples, expected {n} (all channels share 't')")
        out[name] = a
    if n == 0:
        raise ValueError("channels are empty (0 samples)")
    return out
