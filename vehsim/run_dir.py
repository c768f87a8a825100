"""A run directory that is either complete or visibly incomplete, and has one writer.

The files of a run (``OUTPUT_FILES``) are written under temporary names (``.NAME.<pid>.tmp``
beside the final name) and renamed into place only when all of them are complete:
``os.replace`` is atomic, so a file under a final name is always a whole file. Before the
renames, the previous run's files are removed (a run with ``output.parquet = false`` must
not leave an older run's Parquet beside its new metrics); ``metrics.json`` is renamed last
and lists the files of its run (``"outputs"``). A reader's rule: **the directory holds a run
when metrics.json exists, and that run's files are the ones it lists.** A process killed
(even by SIGKILL) while writing leaves at most stale ``.tmp`` files and no metrics.json of a
half-written run; the next run into the directory removes stale temporaries.

:func:`open_run_dir` checks the directory before the simulation (so a path that cannot take
the outputs is an error at once, not after an hour of simulation) and takes an exclusive
lock (``.vehsim.lock``, ``flock``): a second run into the same directory is refused while the
first one holds it.
"""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path

from vehsim.errors import ConfigError

OUTPUT_FILES = ("timeseries.parquet", "ecu_timing.parquet", "run.rrd", "metrics.json")
LOCK_FILE = ".vehsim.lock"


class RunDir:
    """An open, locked run directory (context manager; :func:`open_run_dir` makes one)."""

    def __init__(self, path: Path, lock_fd: int):
        self.path = path
        self._lock_fd = lock_fd
        self._staged: dict[str, Path] = {}

    def staging(self, name: str) -> Path:
        """The temporary path to write output ``name`` to (renamed by :meth:`commit`)."""
        tmp = self.path / f".{name}.{os.getpid()}.tmp"
        self._staged[name] = tmp
        return tmp

    def commit(self) -> dict[str, Path]:
        """Remove the previous run's files, then move the staged ones to their final names,
        metrics.json last. Returns name -> final path."""
        # metrics.json (the mark of a complete run) goes first, the other old files after it
        for name in sorted(OUTPUT_FILES, key=lambda n: n != "metrics.json"):
            _remove(self.path / name)
        final = {}
        for name in sorted(self._staged, key=lambda n: n == "metrics.json"):
            final[name] = self.path / name
            os.replace(self._staged[name], final[name])
        self._staged.clear()
        return final

    def discard(self) -> None:
        """Delete staged files that were not committed (a write that failed or was stopped)."""
        for tmp in self._staged.values():
            _remove(tmp)
        self._staged.clear()

    def close(self) -> None:
        self.discard()
        if self._lock_fd >= 0:
            os.close(self._lock_fd)       # releases the flock
            self._lock_fd = -1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass


def _bad(path: Path, why: str) -> ConfigError:
    return ConfigError("output directory", "--out", str(path), why)


def open_run_dir(path: str | Path) -> RunDir:
    """Check that ``path`` can hold a run's outputs (create it if needed), take its lock and
    clear stale temporaries; a :class:`ConfigError` naming the path and the reason if not."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise _bad(path, "is not a directory; name a directory for the run's outputs")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _bad(path, f"cannot create the directory: {exc.strerror or exc}") from None
    for name in OUTPUT_FILES:
        final = path / name
        if final.exists() and not final.is_file():
            raise _bad(path, f"{name} there is not a file (a directory?); remove it or choose another --out")
    try:
        fd = os.open(path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise _bad(path, f"cannot write there: {exc.strerror or exc}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise _bad(path, "another vehsim run is writing into this directory; wait for it or "
                         "choose another --out") from None
    for stale in path.glob(".*.tmp"):       # left by a killed run (we hold the lock: not a live one)
        _remove(stale)
    for stale in path.glob(".recording.*"):  # a killed long run's column store (vehsim.recording)
        shutil.rmtree(stale, ignore_errors=True)
    return RunDir(path, fd)
