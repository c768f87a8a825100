"""Every registered plug-in's description (:func:`vehsim.plugins.describe`), cached on disk.

Describing a plug-in imports its class, and the classes import what their maths needs
(filterpy, scipy, qpsolvers: about 2 s for the bundled ones), so ``vehsim list`` would pay
that on every call. The descriptions are kept in one JSON file in vehsim's cache directory
(:func:`vehsim.jitcache.cache_root`), keyed to everything a description is read from: the
registered entry points (names and targets), and the name, size and modification time of
every source file of the packages they live in and of vehsim itself. Editing, adding or
removing a plug-in (or upgrading vehsim) therefore starts a fresh file; a cache that cannot
be read or written is skipped (the descriptions are then built, as without it).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import uuid
from pathlib import Path

from vehsim.paths import cache_root
from vehsim.plugins import GROUPS, available, describe

_VEHSIM = Path(__file__).resolve().parent


def _package_dirs(targets: list[str]) -> list[Path]:
    """The directories of the top-level packages the entry points' targets are in (found
    without importing them)."""
    dirs = {_VEHSIM}
    for target in targets:
        top = target.split(":", 1)[0].split(".", 1)[0]
        try:
            spec = importlib.util.find_spec(top)
        except (ImportError, ValueError):
            continue
        if spec is None:
            continue
        if spec.submodule_search_locations:
            dirs.update(Path(p).resolve() for p in spec.submodule_search_locations)
        elif spec.origin:
            dirs.add(Path(spec.origin).resolve())
    return sorted(dirs)


def fingerprint(entries: dict[str, dict[str, str]]) -> str:
    """Hash [hex] of the entry points and the stat of every source file they can read."""
    h = hashlib.sha256(json.dumps(entries, sort_keys=True).encode())
    targets = [t for group in entries.values() for t in group.values()]
    for d in _package_dirs(targets):
        files = sorted(d.rglob("*.py")) if d.is_dir() else [d]
        for f in files:
            try:
                st = f.stat()
            except OSError:
                continue
            h.update(f"{f}:{st.st_size}:{st.st_mtime_ns}".encode())
    return h.hexdigest()[:16]


def _build(entries: dict[str, dict[str, str]]) -> dict[str, dict[str, dict]]:
    out: dict[str, dict[str, dict]] = {}
    for kind, names in entries.items():
        out[kind] = {}
        for name in sorted(names):
            try:
                out[kind][name] = describe(kind, name)
            except Exception as exc:  # noqa: BLE001 (a broken third-party plug-in is listed, not fatal)
                out[kind][name] = {"name": name, "kind": kind, "error": f"{type(exc).__name__}: {exc}"}
    return out


def describe_all() -> dict[str, dict[str, dict]]:
    """kind -> name -> description of every registered plug-in (cached, see the module)."""
    entries = {kind: {ep.name: ep.value for ep in available(kind).values()} for kind in GROUPS}
    try:
        path: Path | None = cache_root() / f"plugins-{fingerprint(entries)}.json"
    except RuntimeError:        # no home directory: no cache
        path = None
    if path is not None:
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):       # none yet, or unreadable: build it
            pass
    text = json.dumps(_build(entries), default=str)     # as the file holds it, built or read
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f"{path.name}.{uuid.uuid4().hex}")
            tmp.write_text(text)
            os.replace(tmp, path)      # atomic: a concurrent `vehsim list` reads a whole file or none
        except OSError:
            pass
    return json.loads(text)
