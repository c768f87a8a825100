"""Batch evaluation from CSV and characteristic-curve plots of a Magic Formula tyre."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from vehsim.errors import ConfigError

from .magic_formula import OUT_NAMES, MagicFormulaTyre

#: Units of the MFeval-named outputs (for CSV headers and plot labels).
OUT_UNITS: dict[str, str] = {
    "Fx": "N", "Fy": "N", "Fz": "N", "Mx": "Nm", "My": "Nm", "Mz": "Nm", "kappa": "-", "alpha": "rad",
    "gamma": "rad", "phit": "1/m", "Vx": "m/s", "P": "Pa", "Re": "m", "rho": "m", "2a": "m", "t": "m",
    "mux": "-", "muy": "-", "omega": "rad/s", "Rl": "m", "2b": "m", "Mzr": "Nm", "Cx": "N/m", "Cy": "N/m",
    "Cz": "N/m", "Kya": "N/rad", "sigmax": "m", "sigmay": "m", "Kxk": "N",
}

_REQUIRED = ("Fz", "kappa", "alpha", "gamma", "phit", "Vx")
_OPTIONAL = ("P", "omega")


def canonical_column(header: str, names) -> str:
    """'Fz[N]' or 'Fz [N]' or ' fz ' -> the matching one of ``names``, case-insensitive (the
    header without its unit if none matches)."""
    base = header.split("[")[0].strip()
    for name in names:
        if base.lower() == name.lower():
            return name
    return base


def parse_columns(path, rows: list[list[str]], names: list[str], wanted, optional,
                  finite_optional: bool) -> dict[str, np.ndarray]:
    """The columns ``wanted`` of the CSV data ``rows[1:]`` (header ``names``, canonical) as
    float arrays, NaN where a column is absent or an ``optional`` cell is blank; a row of the
    wrong length, a cell that is not a number or a non-finite one (in an optional column only
    if ``finite_optional``) is a ConfigError naming ``path``, the row and the column."""
    data = {n: np.full(len(rows) - 1, np.nan) for n in wanted}
    for i, row in enumerate(rows[1:]):
        if len(row) != len(names):
            raise ConfigError(path, f"row {i + 2}", row, f"{len(names)} comma-separated values")
        for name, cell in zip(names, row):
            if name not in data:
                continue
            cell = cell.strip()
            if cell == "" and name in optional:
                continue
            try:
                value = float(cell)
            except ValueError:
                raise ConfigError(path, f"row {i + 2} column {name}", cell, "a number") from None
            if not np.isfinite(value) and (finite_optional or name not in optional):
                raise ConfigError(path, f"row {i + 2} column {name}", cell, "a finite number")
            data[name][i] = value
    return data


def _column_name(header: str) -> str:
    return canonical_column(header, _REQUIRED + _OPTIONAL)


def eval_csv(tir_path, inputs_csv, out_csv, use_mode: int = 111) -> Path:
    """Evaluate a tyre at the rows of ``inputs_csv`` and write MFeval-named outputs.

    Input columns (header row, SI, any order, units in brackets allowed):
    ``Fz kappa alpha gamma phit Vx`` and optionally ``P`` [Pa] (blank/0 ->
    INFLPRES) and ``omega`` [rad/s] (blank -> estimated).  The output CSV
    has a header ``Fx[N],Fy[N],...`` in MFeval's order.
    """
    tyre = MagicFormulaTyre.from_tir(tir_path)
    inputs_csv = Path(inputs_csv)
    try:
        with open(inputs_csv, newline="") as f:
            rows = list(csv.reader(f))
    except FileNotFoundError:
        raise ConfigError(inputs_csv, "file", str(inputs_csv), "an existing CSV file") from None
    if not rows:
        raise ConfigError(inputs_csv, "header", "", f"a header row with columns {', '.join(_REQUIRED)}")
    names = [_column_name(h) for h in rows[0]]
    for req in _REQUIRED:
        if req not in names:
            raise ConfigError(inputs_csv, "header", rows[0], f"must contain column {req!r} (SI units)")
    data = parse_columns(inputs_csv, rows, names, _REQUIRED + _OPTIONAL, _OPTIONAL, finite_optional=False)
    res = tyre.evaluate(*(data[n] for n in _REQUIRED), P=data["P"], omega=data["omega"], use_mode=use_mode)
    out_csv = Path(out_csv)
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    with open(out_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow([f"{n}[{OUT_UNITS[n]}]" for n in OUT_NAMES])
        for i in range(len(rows) - 1):
            w.writerow([f"{res[n][i]:.17g}" for n in OUT_NAMES])
    return out_csv


def plot_curves(tyre: MagicFormulaTyre, out_dir, vx: float | None = None) -> list[Path]:
    """PNG plots of Fx(kappa), Fy(alpha), Mz(alpha) and combined Fx-Fy at 0.5/1/1.5 FNOMIN.

    Zero camber, nominal pressure, Vx = LONGVL (or ``vx``), useMode 111.
    Returns the paths written.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    vx = tyre.longvl if vx is None else float(vx)
    loads = [0.5 * tyre.fnomin, tyre.fnomin, 1.5 * tyre.fnomin]
    kappa = np.linspace(-1.0, 1.0, 401)
    alpha = np.radians(np.linspace(-20.0, 20.0, 401))
    title = f"{tyre.name} (MF {tyre.version}), Vx = {vx:.1f} m/s, P = {tyre.nompres / 1e5:.2f} bar, gamma = 0"
    paths: list[Path] = []

    def save(fig, stem):
        for ax_ in fig.axes:
            ax_.grid(True, alpha=0.3)
            ax_.axhline(0.0, color="k", lw=0.6)
            ax_.axvline(0.0, color="k", lw=0.6)
            ax_.legend(loc="best", fontsize=8)
        fig.tight_layout()
        path = out_dir / f"{tyre.name}_{stem}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    def ev(fz, k, a):
        return tyre.evaluate(fz, k, a, 0.0, 0.0, vx, P=tyre.nompres)

    fig, ax = plt.subplots(figsize=(7.5, 5))
    for fz in loads:
        ax.plot(kappa, ev(fz, kappa, 0.0)["Fx"] / 1e3, label=f"Fz = {fz / 1e3:.1f} kN")
    ax.set(xlabel="longitudinal slip kappa [-]", ylabel="longitudinal force Fx [kN]",
           title="Pure longitudinal slip\n" + title)
    save(fig, "Fx_kappa")

    fig, ax = plt.subplots(figsize=(7.5, 5))
    for fz in loads:
        ax.plot(np.degrees(alpha), ev(fz, 0.0, alpha)["Fy"] / 1e3, label=f"Fz = {fz / 1e3:.1f} kN")
    ax.set(xlabel="slip angle alpha [deg]", ylabel="lateral force Fy [kN]",
           title="Pure lateral slip (ISO-W: Fy < 0 for alpha > 0)\n" + title)
    save(fig, "Fy_alpha")

    fig, ax = plt.subplots(figsize=(7.5, 5))
    for fz in loads:
        ax.plot(np.degrees(alpha), ev(fz, 0.0, alpha)["Mz"], label=f"Fz = {fz / 1e3:.1f} kN")
    ax.set(xlabel="slip angle alpha [deg]", ylabel="aligning moment Mz [N m]",
           title="Self-aligning moment, pure lateral slip\n" + title)
    save(fig, "Mz_alpha")

    fig, ax = plt.subplots(figsize=(7.5, 6))
    kk = np.linspace(-0.3, 0.3, 121)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, fz in enumerate(loads):
        for i, a_deg in enumerate((1.0, 2.0, 4.0, 8.0)):
            r = ev(fz, kk, np.radians(a_deg))
            ax.plot(r["Fx"] / 1e3, r["Fy"] / 1e3, color=colors[j], lw=1.2,
                    label=f"Fz = {fz / 1e3:.1f} kN" if i == 0 else None)
            ax.annotate(f"{a_deg:g} deg", (r["Fx"][60] / 1e3, r["Fy"][60] / 1e3), fontsize=7, color=colors[j])
    ax.set(xlabel="longitudinal force Fx [kN]", ylabel="lateral force Fy [kN]",
           title="Combined slip: kappa -0.3..0.3 at alpha = 1, 2, 4, 8 deg\n" + title)
    ax.set_aspect("equal", adjustable="datalim")
    save(fig, "combined_Fx_Fy")

    return paths
