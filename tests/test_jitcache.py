"""The numba kernel cache is keyed to vehsim's source (vehsim.jitcache): editing any module,
not only the one holding the kernel's entry point, starts a fresh cache; the cache never
falls back to numba's in-tree location and never breaks ``import vehsim``."""

from __future__ import annotations

import os
import time

import numba

import vehsim.jitcache  # noqa: F401  (configures the cache on import)
from vehsim import jitcache


def test_cache_dir_is_keyed_to_the_current_source():
    assert numba.config.CACHE_DIR.endswith(f"numba-{jitcache.source_fingerprint()}")
    names = {p.name for p in jitcache.kernel_sources()}
    # kernels, and the modules whose values the kernels freeze in as constants
    assert {"plant.py", "actuators.py", "magic_formula.py", "channels.py", "vehicle.py", "tir.py"} <= names


def test_fingerprint_follows_every_module(tmp_path, monkeypatch):
    (tmp_path / "plant.py").write_text("import numba\nfrom channels import I\n@numba.njit(cache=True)\ndef f(x): return x[I]\n")
    (tmp_path / "channels.py").write_text("I = 0\n")
    monkeypatch.setattr(jitcache, "_PACKAGE", tmp_path)
    before = jitcache.source_fingerprint()
    (tmp_path / "channels.py").write_text("I = 1\n")      # a frozen constant changed: new cache
    assert jitcache.source_fingerprint() != before


def test_cache_root_honours_numba_cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert jitcache.cache_root() == tmp_path / "vehsim"
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert jitcache.cache_root() == tmp_path / "xdg" / "vehsim"


def test_unwritable_cache_root_falls_back_to_a_temporary_directory(tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))       # cannot hold directories
    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)
    got = jitcache.configure()
    assert got.is_dir() and os.access(got, os.W_OK)
    assert str(blocker) not in str(got) and numba.config.CACHE_DIR == str(got)


def test_stale_caches_are_removed_and_a_vanishing_one_is_no_error(tmp_path, monkeypatch):
    keep, old, recent = (tmp_path / f"numba-{n}" for n in ("keep", "old", "recent"))
    for d in (keep, old, recent):
        d.mkdir()
    week = jitcache.STALE_AFTER + 60.0
    os.utime(old, (time.time() - week, time.time() - week))
    os.utime(keep, (time.time() - week, time.time() - week))
    gone = tmp_path / "numba-gone"
    real_glob = type(tmp_path).glob
    # another process removed numba-gone between our listing and our stat: no error
    monkeypatch.setattr(type(tmp_path), "glob", lambda self, pat: list(real_glob(self, pat)) + [gone])
    jitcache.remove_stale(tmp_path, keep)
    assert keep.is_dir() and recent.is_dir() and not old.exists()
