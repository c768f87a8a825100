"""The report of ``vehsim tyre fit``: ``fit.json``, ``report.md`` and one PNG per group.

Per group: the RMS force error [N] and as % of the group's peak |force| (start file, GA
optimum, refined result), the parameter table (start, fitted, bounds of eq 18, a flag where
the result sits on a bound, the keys left at the start value and why), and overlays of measured
and fitted force with the residual, one panel per load.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from .fit import FitOptions, FitResult, GroupFit, GroupModel, group_rows, thinned
from .fit_data import ForceData

MAX_CURVES = 10  # distinct values of the other slip drawn as separate curves (else a scatter)


def load_levels(fz: np.ndarray) -> list[tuple[float, np.ndarray]]:
    """(representative load [N], row mask) per load: the distinct loads of a test grid (up to
    6), else three load bands of equal counts."""
    levels = np.unique(np.round(fz))
    if len(levels) <= 6:
        return [(float(v), np.round(fz) == v) for v in levels]
    edges = np.quantile(fz, [0.0, 1 / 3, 2 / 3, 1.0])
    out = []
    for i in range(3):
        mask = (fz >= edges[i]) & ((fz < edges[i + 1]) if i < 2 else (fz <= edges[i + 1]))
        if mask.any():
            out.append((float(np.median(fz[mask])), mask))
    return out


def curve_errors(truth, p_fit: np.ndarray, loads=(0.5, 0.75, 1.0, 1.25, 1.5)) -> dict[str, float]:
    """RMS of fitted - true force per group, % of the group's true peak |force|, noise-free on
    :func:`~vehsim.tyre.fit_data.slip_grid` at ``loads`` x FNOMIN of ``truth`` (a
    MagicFormulaTyre): how well the fitted parameters ``p_fit`` reproduce known curves."""
    from .fit_data import slip_grid
    from .fit_groups import GROUPS
    from .magic_formula import INDEX, MagicFormulaTyre

    g = slip_grid(truth.fnomin, truth.longvl, loads=loads)
    args = (g["Fz"], g["kappa"], g["alpha"], g["gamma"], g["phit"], g["Vx"])
    true = truth.evaluate(*args, use_mode=111)
    fitted = MagicFormulaTyre(truth.name, truth.source, int(p_fit[INDEX["FITTYP"]]), "", p_fit).evaluate(*args)
    rows = {"pure_x": g["alpha"] == 0.0, "pure_y": g["kappa"] == 0.0}
    rows["combined"] = ~rows["pure_x"] & ~rows["pure_y"]
    out = {}
    for grp in GROUPS:
        m = rows[grp.rows]
        err = fitted[grp.force][m] - true[grp.force][m]
        out[grp.name] = float(100.0 * np.sqrt(np.mean(err ** 2)) / np.max(np.abs(true[grp.force][m])))
    return out


def _group_json(g: GroupFit) -> dict:
    pct = (lambda v: 100.0 * v / g.peak)
    return {
        "name": g.group.name, "title": g.group.title, "force": g.group.force,
        "equations": g.group.equations, "rows": g.n_rows, "peak_N": g.peak,
        "rms_N": g.rms, "rms_pct_of_peak": pct(g.rms),
        "rms_start_N": g.rms_start, "rms_start_pct_of_peak": pct(g.rms_start),
        "rms_ga_N": g.rms_ga, "rms_ga_pct_of_peak": pct(g.rms_ga),
        "seconds": g.seconds, "ga_evaluations": g.ga_evaluations, "ls_evaluations": g.ls_evaluations,
        "parameters": [{"key": k, "start": float(s), "fitted": float(f), "lo": float(lo), "hi": float(hi),
                        "at_bound": bool(b)}
                       for k, s, f, lo, hi, b in zip(g.keys, g.start, g.fitted, g.lo, g.hi, g.at_bound)],
        "frozen": g.frozen,
    }


def _markdown(summary: dict) -> str:
    lines = [f"# vehsim tyre fit: {Path(summary['data']).name}", "",
             (f"Data `{summary['data']}` ({summary['rows']} rows, {summary['dropped']} unloaded rows "
             f"dropped), start `{summary['start']}`, result `{summary['tir']}`; seed "
             f"{summary['options']['seed']}, {summary['options']['generations']} generations x "
             f"{summary['options']['population']}; {summary['seconds']:.1f} s."), ""]
    if summary["set_from_data"]:
        lines += ["Set from the data (validity ranges widened to cover it; INFLPRES: its pressure): " + ", ".join(
            f"{k} = {v:.6g}" for k, v in summary["set_from_data"].items()), ""]
    lines += ["| group | rows | peak [N] | RMS start | RMS GA | RMS fitted | time [s] |", "|---|---|---|---|---|---|---|"]
    for g in summary["groups"]:
        lines.append(f"| {g['name']} ({g['title']}) | {g['rows']} | {g['peak_N']:.0f} | "
                     f"{g['rms_start_N']:.1f} N ({g['rms_start_pct_of_peak']:.2f} %) | "
                     f"{g['rms_ga_N']:.1f} N ({g['rms_ga_pct_of_peak']:.2f} %) | "
                     f"{g['rms_N']:.1f} N ({g['rms_pct_of_peak']:.2f} %) | {g['seconds']:.1f} |")
    for g in summary["groups"]:
        lines += ["", f"## {g['name']}: {g['title']} ({g['equations']})", "",
                  "| key | start | fitted | lower bound | upper bound | |", "|---|---|---|---|---|---|"]
        for p in g["parameters"]:
            flag = "**at bound**" if p["at_bound"] else ""
            lines.append(f"| {p['key']} | {p['start']:.6g} | {p['fitted']:.6g} | {p['lo']:.6g} | "
                         f"{p['hi']:.6g} | {flag} |")
        for key, why in g["frozen"].items():
            lines.append(f"| {key} | left at the start value | | | | {why} |")
    return "\n".join(lines) + "\n"


def plot_group(g: GroupFit, data: ForceData, p_fit: np.ndarray, opts: FitOptions, path: Path) -> Path:
    """Measured vs fitted force and the residual over slip, one column per load."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = data.subset(thinned(group_rows(data, g.group, opts), opts.max_rows))
    model = GroupModel(p_fit, g.keys, rows, g.group.force, opts.use_mode).force(g.fitted)
    measured = rows[g.group.force]
    x_name, other = ("alpha", "kappa") if g.group.name == "fy" else ("kappa", "alpha")
    x = np.degrees(rows[x_name]) if x_name == "alpha" else rows[x_name]
    levels = load_levels(rows["Fz"])
    fig, axes = plt.subplots(2, len(levels), figsize=(4.2 * len(levels), 6.5), squeeze=False,
                             sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    for col, (fz, mask) in enumerate(levels):
        ax, axr = axes[0, col], axes[1, col]
        curves = np.unique(np.round(rows[other][mask], 4))
        for v in (curves if len(curves) <= MAX_CURVES else [None]):
            m = mask if v is None else mask & (np.round(rows[other], 4) == v)
            order = np.argsort(x[m])
            label = None if v is None else (f"alpha {np.degrees(v):.1f} deg" if other == "alpha" else f"kappa {v:.2f}")
            line = ax.plot(x[m][order], model[m][order], lw=1.2, label=label)[0]
            ax.plot(x[m], measured[m], ".", ms=3, color=line.get_color())
        axr.plot(x[mask], model[mask] - measured[mask], ".", ms=3)
        ax.set_title(f"Fz = {fz / 1e3:.2f} kN")
        axr.set_xlabel("slip angle alpha [deg]" if x_name == "alpha" else "longitudinal slip kappa [-]")
        for a in (ax, axr):
            a.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel(f"{g.group.force} [N] (dots measured, lines fitted)")
    axes[1, 0].set_ylabel("fitted - measured [N]")
    if len(np.unique(np.round(rows[other], 4))) <= MAX_CURVES and g.group.rows == "combined":
        axes[0, -1].legend(fontsize=7, loc="best")
    fig.suptitle(f"{g.group.title} ({g.group.equations}): RMS {g.rms:.1f} N = {100 * g.rms / g.peak:.2f} % of peak")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_report(result: FitResult, data: ForceData, start_path, tir_path, out_dir, seconds: float,
                 plots: bool = True) -> dict:
    """Write fit.json, report.md and (``plots``) fit_<group>.png into ``out_dir``; returns their
    paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fitted_keys = {k for g in result.groups for k in g.keys}
    summary = {
        "data": str(data.source), "rows": len(data), "dropped": data.dropped, "start": str(start_path),
        "tir": str(tir_path), "seconds": seconds, "options": dataclasses.asdict(result.options),
        "set_from_data": {k: v for k, v in result.values.items() if k not in fitted_keys},
        "groups": [_group_json(g) for g in result.groups],
    }
    paths = {"json": out_dir / "fit.json", "markdown": out_dir / "report.md"}
    paths["json"].write_text(json.dumps(summary, indent=2) + "\n")
    paths["markdown"].write_text(_markdown(summary))
    for g in result.groups if plots else ():
        paths[f"png_{g.group.name}"] = plot_group(g, data, result.p_fit, result.options,
                                                  out_dir / f"fit_{g.group.name}.png")
    return paths
