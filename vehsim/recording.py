"""Where a run's channels go while it runs: memory for ordinary runs, disk for long ones.

A run is recorded in chunks of physics steps (:func:`chunk_steps`). An ordinary run is one
chunk held in memory, exactly as before. A run whose record would not fit comfortably in
memory (``MEMORY_LIMIT_BYTES``: soak tests, hour-long drive cycles) streams each chunk to a
column store on disk (one ``.npy`` file per channel) and keeps one chunk in memory, so its
memory stays flat however long it runs. Its channels are then read from disk on demand
(:class:`ColumnStore`: each access maps that one column, read-only), which everything that
evaluates or writes a run handles without loading the whole record at once.

Where the store lives: ``.recording.<pid>/`` in the run directory, removed when the outputs
are written (the channels are then read from timeseries.parquet, see
:meth:`ColumnStore.move_to_parquet`), or a temporary directory for runs without outputs,
removed with the result.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import weakref
from collections.abc import Iterator, MutableMapping
from pathlib import Path

import numpy as np

from vehsim.errors import ConfigError

MEMORY_LIMIT_BYTES = 1 << 30      # a record above this streams to disk
CHUNK_SECONDS = 30.0              # simulated time per chunk of a streamed run [s]
RECORD_MODES = ("auto", "memory", "disk")


def chunk_steps(n_steps: int, n_columns: int, dt: float, mode: str = "auto") -> int:
    """Steps per recording chunk: the whole run in memory, or ``CHUNK_SECONDS`` when the
    run streams (``mode``: auto | memory | disk)."""
    if mode not in RECORD_MODES:
        raise ConfigError("simulate()", "record", mode, f"one of {', '.join(RECORD_MODES)}")
    streams = mode == "disk" or (mode == "auto" and n_steps * n_columns * 8 > MEMORY_LIMIT_BYTES)
    if not streams:
        return n_steps
    return min(max(round(CHUNK_SECONDS / dt), 1), n_steps)


class ColumnStore(MutableMapping):
    """A run's channels on disk, one ``.npy`` per channel, read on demand; channels set
    afterwards (derived ones) are held in memory. Behaves as the ``dict`` of an ordinary run."""

    def __init__(self, directory: Path, n_rows: int, *, owned: bool):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.n_rows = n_rows           # capacity; ``rows`` the rows written
        self.rows = 0
        self._files: dict[str, Path] = {}
        self._extra: dict[str, np.ndarray] = {}
        self._parquet: Path | None = None
        self._cleanup = weakref.finalize(self, shutil.rmtree, str(self.directory), True) if owned else None

    @classmethod
    def temporary(cls, n_rows: int, n_columns: int, parent: Path | None = None, *, source=None,
                  duration: float = 0.0) -> ColumnStore:
        """A store in a new directory (in ``parent``, else the system's temporary directory),
        deleted with the store. A ConfigError naming ``duration`` if the disk there cannot
        hold the record (``n_columns`` channels; the written Parquet needs less again)."""
        if parent is not None:
            Path(parent).mkdir(parents=True, exist_ok=True)
        where = Path(parent) if parent is not None else Path(tempfile.gettempdir())
        need, free = n_rows * n_columns * 8, shutil.disk_usage(where).free
        if need > free:
            raise ConfigError(source, "duration", duration,
                              f"the record of this run needs {need / 1e9:.1f} GB on disk while it runs; "
                              f"{free / 1e9:.1f} GB are free in {where}: a shorter duration, or more space")
        return cls(Path(tempfile.mkdtemp(prefix=".recording.", dir=parent)), n_rows, owned=True)

    def append(self, chunk: dict[str, np.ndarray]) -> None:
        """Write the next rows (every channel the same length; a channel missing from a chunk,
        or new in it, is NaN where it has no values)."""
        size = len(next(iter(chunk.values()))) if chunk else 0
        lo, hi = self.rows, self.rows + size
        if hi > self.n_rows:
            raise ValueError(f"recording full: {hi} rows > {self.n_rows}")
        for name in [*chunk, *(k for k in self._files if k not in chunk)]:   # channel order kept
            col = self._column(name, lo)
            col[lo:hi] = chunk.get(name, math.nan)
            col.flush()
            del col
        self.rows = hi

    def _column(self, name: str, filled: int) -> np.memmap:
        if name not in self._files:
            path = self.directory / f"{len(self._files)}.npy"
            col = np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=(self.n_rows,))
            col[:filled] = math.nan
            self._files[name] = path
            return col
        return np.load(self._files[name], mmap_mode="r+")

    def move_to_parquet(self, parquet: Path) -> None:
        """Serve the stored channels from ``parquet`` (the run's written timeseries) from now
        on and delete the column files."""
        self._parquet = Path(parquet)
        shutil.rmtree(self.directory, ignore_errors=True)

    # ---- the mapping -----------------------------------------------------------------------

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self._extra:
            return self._extra[name]
        if name not in self._files:
            raise KeyError(name)
        if self._parquet is not None:
            import pyarrow.parquet as pq
            return pq.read_table(self._parquet, columns=[name]).column(0).to_numpy()
        return np.load(self._files[name], mmap_mode="r")[:self.rows]

    def __setitem__(self, name: str, value: np.ndarray) -> None:
        self._extra[name] = value

    def __delitem__(self, name: str) -> None:
        if name in self._extra:
            del self._extra[name]
        else:
            del self._files[name]

    def __iter__(self) -> Iterator[str]:
        yield from self._files
        yield from (k for k in self._extra if k not in self._files)

    def __len__(self) -> int:
        return len(self._files.keys() | self._extra.keys())

    def __ior__(self, other):
        self.update(other)
        return self

    def __or__(self, other):
        return {**dict(self.items()), **other}
