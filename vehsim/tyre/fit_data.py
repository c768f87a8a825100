"""Measured tyre forces for ``vehsim tyre fit``: a CSV table or a run's ``timeseries.parquet``.

CSV: a header row naming at least ``Fz kappa alpha gamma Vx Fx Fy`` (any order, case-insensitive,
units in brackets allowed: ``Fx[N]``), optionally ``P`` [Pa]; other columns are ignored. SI
units and ISO-W axes, as :mod:`vehsim.tyre.magic_formula`. The output of ``vehsim tyre eval``
is such a table: MFeval's outputs carry the inputs Fz kappa alpha gamma phit Vx P.

Parquet: the plant's per-wheel channels ``fz_<w> kappa_<w> alpha_<w> gamma_<w> fx_<w> fy_<w>``
of the four wheels stacked, with the body's ``vx`` as every wheel's Vx. The wheels on the
other side than the start file's TYRESIDE are mirrored back (alpha, gamma, Fy change sign, as
the plant mirrors them), and samples below 1 m/s (slip ill-defined) are dropped.

Rows with Fz = 0 (a wheel off the ground) carry no information and are dropped.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehsim.errors import ConfigError
from vehsim.tyre.curves import canonical_column, parse_columns

REQUIRED = ("Fz", "kappa", "alpha", "gamma", "Vx", "Fx", "Fy")
OPTIONAL = ("P",)
WHEELS = ("fl", "fr", "rl", "rr")
MIN_SPEED = 1.0  # m/s: below it a run's slip values are dominated by the low-speed floor


@dataclass(frozen=True)
class ForceData:
    """Measured forces, one row per sample: Fz [N], kappa [-], alpha [rad], gamma [rad],
    Vx [m/s], Fx [N], Fy [N], P [Pa] (NaN: the tyre's INFLPRES)."""

    source: Path
    columns: dict[str, np.ndarray]
    dropped: int = 0

    def __len__(self) -> int:
        return len(self.columns["Fz"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def subset(self, mask: np.ndarray) -> ForceData:
        return ForceData(self.source, {k: v[mask] for k, v in self.columns.items()}, self.dropped)


def _canonical(header: str) -> str:
    return canonical_column(header, REQUIRED + OPTIONAL)


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    try:
        with open(path, newline="", encoding="utf-8", errors="replace") as f:
            rows = [r for r in csv.reader(f) if any(c.strip() for c in r)]
    except OSError as exc:
        raise ConfigError(path, "file", str(path), f"a readable CSV file ({exc.strerror})") from None
    need = f"a header row with columns {' '.join(REQUIRED)} [and P] (SI units) and data rows"
    if not rows:
        raise ConfigError(path, "header", "", need + " (the file is empty)")
    names = [_canonical(h) for h in rows[0]]
    for req in REQUIRED:
        if req not in names:
            raise ConfigError(path, "header", rows[0], f"must contain column {req!r} ({need})")
    if len(rows) < 2:
        raise ConfigError(path, "rows", 0, need + " (no data rows)")
    present = [n for n in REQUIRED + OPTIONAL if n in names]
    data = parse_columns(path, rows, names, present, OPTIONAL, finite_optional=True)
    if "P" not in data:
        data["P"] = np.full(len(rows) - 1, np.nan)
    return data


def _read_parquet(path: Path, side: str) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except Exception as exc:  # noqa: BLE001  (pyarrow raises several types for a bad file)
        raise ConfigError(path, "file", str(path), f"a readable Parquet file ({type(exc).__name__})") from None
    have = set(table.column_names)
    need = [f"{q}_{w}" for q in ("fz", "kappa", "alpha", "gamma", "fx", "fy") for w in WHEELS] + ["vx"]
    for name in need:
        if name not in have:
            raise ConfigError(path, "channel", name, "a run's timeseries.parquet with the per-wheel "
                              "channels fz kappa alpha gamma fx fy (_fl _fr _rl _rr) and vx")
    col = {n: np.asarray(table.column(n).to_numpy(zero_copy_only=False), dtype=np.float64) for n in need}
    mirrored = ("fr", "rr") if side == "LEFT" else ("fl", "rl")
    parts: dict[str, list[np.ndarray]] = {n: [] for n in REQUIRED}
    for w in WHEELS:
        s = -1.0 if w in mirrored else 1.0
        for name, q, sign in (("Fz", "fz", 1.0), ("kappa", "kappa", 1.0), ("alpha", "alpha", s),
                              ("gamma", "gamma", s), ("Fx", "fx", 1.0), ("Fy", "fy", s)):
            parts[name].append(sign * col[f"{q}_{w}"])
        parts["Vx"].append(col["vx"])
    data = {n: np.concatenate(v) for n, v in parts.items()}
    keep = np.abs(data["Vx"]) >= MIN_SPEED
    for v in data.values():
        keep &= np.isfinite(v)
    data = {n: v[keep] for n, v in data.items()}
    data["P"] = np.full(len(data["Fz"]), np.nan)
    return data


def load_force_data(path, side: str = "LEFT") -> ForceData:
    """Read measured forces from a CSV or a ``timeseries.parquet`` (see the module docstring);
    ``side`` is the TYRESIDE of the file the data will be fitted to."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(path, "file", str(path), "an existing CSV of measured forces or a run's "
                          "timeseries.parquet")
    data = _read_parquet(path, side) if path.suffix.lower() == ".parquet" else _read_csv(path)
    if np.any(data["Fz"] < 0.0):
        i = int(np.argmax(data["Fz"] < 0.0))
        raise ConfigError(path, f"row {i + 2} column Fz", float(data["Fz"][i]), "allowed >= 0 N")
    loaded = data["Fz"] > 0.0
    if not loaded.any():
        raise ConfigError(path, "Fz", 0.0, "some rows with Fz > 0 N (every row is unloaded)")
    return ForceData(path, {n: v[loaded] for n, v in data.items()}, int((~loaded).sum()))


def slip_grid(fnomin: float, vx: float, loads=(0.5, 1.0, 1.5), kappa_max: float = 0.3,
              alpha_max_deg: float = 12.0) -> dict[str, np.ndarray]:
    """Inputs of a pure + combined slip test at ``loads`` x ``fnomin`` [N], speed ``vx`` [m/s],
    zero camber: pure kappa sweeps in [-kappa_max, kappa_max] (61 points), pure alpha sweeps in
    [-alpha_max, alpha_max] (49 points), and a combined grid of 25 kappa x 8 alpha. Columns
    Fz kappa alpha gamma phit Vx, as ``vehsim tyre eval`` takes them."""
    a_max = np.radians(alpha_max_deg)
    kx = np.linspace(-kappa_max, kappa_max, 61)
    ay = np.linspace(-a_max, a_max, 49)
    kc, ac = np.meshgrid(np.linspace(-kappa_max, kappa_max, 25),
                         a_max * np.array([-0.85, -0.5, -0.25, -0.08, 0.08, 0.25, 0.5, 0.85]))
    kappa = np.concatenate([kx, np.zeros_like(ay), kc.ravel()])
    alpha = np.concatenate([np.zeros_like(kx), ay, ac.ravel()])
    n = len(kappa)
    fz = np.repeat(np.asarray(loads, dtype=np.float64) * fnomin, n)
    return {"Fz": fz, "kappa": np.tile(kappa, len(loads)), "alpha": np.tile(alpha, len(loads)),
            "gamma": np.zeros(len(fz)), "phit": np.zeros(len(fz)), "Vx": np.full(len(fz), float(vx))}


def write_columns_csv(columns: dict[str, np.ndarray], path) -> Path:
    """A CSV with a header of the column names and one row per sample (%.17g)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(columns)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in zip(*(columns[n] for n in names)):
            w.writerow([f"{v:.17g}" for v in row])
    return path
