"""Where the bundled data lives: ``models/`` and ``scenarios/`` of a checkout, or the copies
an installed wheel carries inside the package (pyproject maps them to vehsim/models and
vehsim/scenarios)."""

from __future__ import annotations

import os
from pathlib import Path

from vehsim.errors import ConfigError

_PACKAGE = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    checkout = _PACKAGE.parent / name
    return checkout if checkout.is_dir() and (_PACKAGE.parent / "pyproject.toml").is_file() else _PACKAGE / name


MODELS_DIR = _data_dir("models")
SCENARIOS_DIR = _data_dir("scenarios")
CAR14_XML = MODELS_DIR / "car14.xml"


def cache_root() -> Path:
    """Where vehsim caches what it computed (compiled kernels, plug-in descriptions):
    ``$NUMBA_CACHE_DIR/vehsim`` if the user set one, else ``$XDG_CACHE_HOME`` (or ~/.cache)/vehsim."""
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return Path(user) / "vehsim"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "vehsim"


def is_file(path: str | Path) -> bool:
    """``Path(path).is_file()``, False (not an OSError or ValueError) for a name the system
    cannot look up: too long, or with a NUL byte in it."""
    try:
        return Path(path).is_file()
    except (OSError, ValueError):
        return False


def relative_to(name: str, source) -> str:
    """``name`` as a path relative to the folder of the file ``source`` that gives it, when
    it has a suffix, is not absolute and that file exists; else ``name`` unchanged (a bundled
    name, or a path from the working directory)."""
    p = Path(name)
    if source and not p.is_absolute() and p.suffix:
        cand = Path(source).parent / p
        if is_file(cand):
            return str(cand)
    return name


def resolve_scenario(name: str) -> Path:
    """A path, or the name of a bundled scenario (scenarios/<name>.toml)."""
    p = Path(name)
    if is_file(p):
        return p
    bundled = SCENARIOS_DIR / f"{name.removesuffix('.toml')}.toml"
    if is_file(bundled):
        return bundled
    known = ", ".join(sorted(q.stem for q in SCENARIOS_DIR.glob("*.toml")))
    raise ConfigError(name, "<file>", name, f"scenario file not found; bundled: {known}")


def resolve_tyre(name: str, source=None, field: str = "tyre") -> Path:
    """A .tir path, or the name of a bundled tyre (models/tyres/<name>.tir); ``source`` and
    ``field`` name the file and field that gave it, for the error message."""
    path = Path(name)
    given = path.suffix.lower() == ".tir"
    if not given:
        path = MODELS_DIR / "tyres" / f"{name}.tir"
    if not is_file(path):
        known = ", ".join(sorted(p.stem for p in (MODELS_DIR / "tyres").glob("*.tir")))
        where = (f" (a relative path is read from the folder of {Path(source).name})"
                 if given and source is not None and not Path(name).is_absolute() else "")
        raise ConfigError(source, field, name, f"tyre file not found{where}; bundled: {known}")
    return path
