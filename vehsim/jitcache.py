"""Numba's on-disk kernel cache, keyed to vehsim's source.

Numba re-compiles a cached kernel only when the file of the decorated function changes, not
when a kernel it calls or inlines from another module does (numba issue #6845), nor when a
module-level value it froze in as a constant changes (``channels.TRUTH_INDEX``, the .tir
parameter index, ``vehicle.GRAVITY``): after an edit or an upgrade, a cached
``plant.step_kernel`` could run the old physics or write the old channel layout.
:func:`configure` therefore points numba's cache at a directory named after a hash of the
numba version and every module of the package, before any kernel is decorated; any change
starts a fresh cache (compilation once, of the kernels a run uses, when it first calls them).

Every module with kernels imports numba from here (``from vehsim.jitcache import numba``), so
the cache is set when numba is first needed, not by ``import vehsim``: a command that runs
no kernel (``vehsim --help``, ``list``, a bad-input error) never imports numba (0.3 s).
Side effect: ``numba.config.CACHE_DIR`` is set for the whole process, so a plug-in's own
``@njit(cache=True)`` kernels decorated after vehsim's kernel modules are imported (as in
any run: loading a scenario imports the tyre kernels) are cached there too.
The cache is best effort: :func:`configure` never raises; without a writable directory it
uses a fresh temporary one (never numba's in-tree fallback, which has the staleness above).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
import uuid
from pathlib import Path

import numba

from vehsim.paths import cache_root  # noqa: F401  (the cache's root, shared with other caches)

_PACKAGE = Path(__file__).resolve().parent
STALE_AFTER = 7 * 86400.0  # s: another version's cache not used for this long is removed


def kernel_sources() -> list[Path]:
    """Every module of the package, in a stable order: kernels freeze values of modules that
    do not mention numba (channel indices, parameter layouts, constants)."""
    return sorted(_PACKAGE.rglob("*.py"))


def source_fingerprint() -> str:
    """Hash [hex] of the numba version and the package modules' names and contents."""
    h = hashlib.sha256(numba.__version__.encode())
    for path in kernel_sources():
        h.update(str(path.relative_to(_PACKAGE)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".probe-{uuid.uuid4().hex}"
        probe.write_bytes(b"")
        probe.unlink()
        os.utime(path)  # marks this version's cache as in use (see remove_stale)
        return True
    except OSError:
        return False


def remove_stale(root: Path, keep: Path) -> None:
    """Remove other versions' caches under ``root`` unused for :data:`STALE_AFTER` (best
    effort: another process may be removing or using them at the same time)."""
    try:
        candidates = list(root.glob("numba-*"))
    except OSError:
        return
    for old in candidates:
        try:
            if old == keep or time.time() - old.stat().st_mtime <= STALE_AFTER:
                continue
            doomed = old.with_name(f"{old.name}.removing-{uuid.uuid4().hex}")
            old.rename(doomed)  # atomic: a concurrent process sees it gone, not half-deleted
        except OSError:
            continue
        shutil.rmtree(doomed, ignore_errors=True)


def configure() -> Path:
    """Set ``numba.config.CACHE_DIR`` to this source's cache directory and return it."""
    name = f"numba-{source_fingerprint()}"
    try:
        root = cache_root()
        current = root / name
        if _writable(current):
            numba.config.CACHE_DIR = str(current)
            remove_stale(root, current)
            return current
    except (OSError, RuntimeError):  # no home directory, unreadable parents
        pass
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    current = Path(tempfile.gettempdir()) / f"vehsim-{uid}" / name
    if not _writable(current):
        current = Path(tempfile.mkdtemp(prefix="vehsim-numba-"))
    numba.config.CACHE_DIR = str(current)
    return current


configure()  # on first import: before any module that imports numba from here decorates a kernel
