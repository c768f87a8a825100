"""The PNG plots of the validation report: time-series panels, the quarter car's frequency
response and the launches."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vehsim.reference.launch import MPH
from vehsim.reference.quarter_car import QuarterCar


def _pyplot():
    """matplotlib.pyplot on the file-only Agg backend, imported on first use: it takes about a
    second to import and only a report with plots needs it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_panels(path: Path, title: str, t, panels: list[tuple[str, list[tuple[str, np.ndarray, np.ndarray, str]]]]):
    """Panels stacked on one time axis, each (y label, [(legend, x, y, matplotlib style)])."""
    plt = _pyplot()
    n = len(panels)
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.2 * n + 0.6), sharex=True, squeeze=False)
    for ax, (ylabel, curves) in zip(axes[:, 0], panels):
        for label, x, y, style in curves:
            ax.plot(x, y, style, label=label, lw=1.4)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_quarter_car(path: Path, qc: QuarterCar, f: np.ndarray, zs: np.ndarray, zu: np.ndarray,
                     ratio: np.ndarray) -> Path:
    """|zs/z0|, |zu/z0| of vehsim (points at the measured frequencies ``f`` [Hz]) over the
    reference curves, and the relative error of |zs/z0| (``ratio``)."""
    plt = _pyplot()
    ff = np.logspace(np.log10(0.3), np.log10(25), 600)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    a1.loglog(ff, np.abs(qc.sprung_response(ff)), "r-", label="quarter car (seed 002 eqs 3.10-3.11)")
    a1.loglog(f, zs, "bo", ms=4, label="vehsim quarter_car_ref, front-left corner")
    a1.loglog(ff, np.abs(qc.unsprung_response(ff)), "m--", lw=1, label="reference |zu/z0|")
    a1.loglog(f, zu, "gs", ms=3, label="vehsim |zu/z0|")
    a1.axvline(1.05, color="k", lw=0.5, ls=":")
    a1.axvline(11.2, color="k", lw=0.5, ls=":")
    a1.set_ylabel("|z / z0|")
    a1.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=8)
    a2.semilogx(f, 100 * ratio, "bo-", ms=4)
    a2.axhspan(-5, 5, color="g", alpha=0.1)
    a2.axvline(15, color="k", lw=0.5, ls=":")
    a2.set_ylabel("|zs/z0| error [%]")
    a2.set_xlabel("road frequency [Hz]")
    a2.grid(True, which="both", alpha=0.3)
    fig.suptitle("Sprung-mass response to road displacement: vehsim vs seed 002 quarter car", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_launches(path: Path, curves) -> Path:
    """Speed over time of each car's launches (one panel a car) with the published splits;
    ``curves``: (case, plant result, plant result on the seed's inputs, 1-D model t, v, 0-60 mph
    time, identified wheel power or None) per car."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(curves), figsize=(12, 4.4), squeeze=False)
    for ax, (case, res, res_s, tr, vr, t60, power) in zip(axes[0], curves):
        ax.plot(res["t"], res["speed"] / MPH, "b-", lw=1.6, label="vehsim, published envelope" if power is None
                else f"vehsim, {power / 1e3:.1f} kW identified")
        ax.plot(tr, vr / MPH, "k--", lw=1.2, label="1-D model (seed 002 eqs 3.12-3.13), same inputs")
        ax.plot(res_s["t"], res_s["speed"] / MPH, "-", color="0.6", lw=1.2, label=case.seed_label)
        for p, mk in zip(case.tests, ("o", "s", "^")):
            ts, vs = zip(*sorted((t, v) for v, t in p.splits.items()))
            ax.plot(ts, vs, mk, ms=7, mfc="none", mew=1.6, label=p.source)
        ax.axhline(60.0, color="k", lw=0.6, ls=":")
        top = max(max(p.splits) for p in case.tests)
        ax.set_xlim(0, max(max(p.splits.values()) for p in case.tests) * 1.1)
        ax.set_ylim(0, top * 1.08)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("speed [mph]")
        ax.set_title(f"{case.vehicle}: 0-60 mph {t60:.2f} s")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
