"""The validation suite run as a whole: every check, the Markdown report, the command line's
entry point (``vehsim validate`` calls :func:`main`)."""

from __future__ import annotations

import math
import time
from pathlib import Path

from vehsim import __version__
from vehsim.output import package_versions
from vehsim.validate.acceleration import check_acceleration
from vehsim.validate.coastdown import check_coastdown
from vehsim.validate.energy import check_energy
from vehsim.validate.harness import CheckResult
from vehsim.validate.linear_range import check_linear
from vehsim.validate.planar7_check import check_planar7
from vehsim.validate.quarter_car import check_quarter_car

CHECKS = (check_planar7, check_quarter_car, check_acceleration, check_linear, check_coastdown, check_energy)


def run_suite(quick: bool = False, out_dir: Path | None = None) -> list[CheckResult]:
    """Run every check; with ``out_dir``, plots go there."""
    results = []
    for check in CHECKS:
        try:
            results.append(check(out_dir, quick))
        except Exception as exc:  # a check that crashes is a failed check, reported as such
            results.append(CheckResult(check.__name__, "-", "-", False, notes=f"{type(exc).__name__}: {exc}"))
    return results


def _fmt(x) -> str:
    if x is None:
        return ""
    if isinstance(x, str):
        return x
    if isinstance(x, bool):
        return "yes" if x else "no"
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    return f"{x:.4g}"


def write_report(results: list[CheckResult], out_dir: Path, quick: bool, wall: float) -> Path:
    lines = ["# vehsim validation report", "",
             f"vehsim {__version__}, mode {'quick' if quick else 'full'}, {time.strftime('%Y-%m-%d %H:%M:%S')}, "
             f"wall time {wall:.0f} s.", "",
             "Versions: " + ", ".join(f"{k} {v}" for k, v in package_versions().items()), "",
             "| check | result | runtime [s] |", "|---|---|---|"]
    for r in results:
        lines.append(f"| {r.name} | {'PASS' if r.passed else 'FAIL'} | {r.runtime:.1f} |")
    for r in results:
        lines += ["", f"## {r.name}: {'PASS' if r.passed else 'FAIL'}", "", f"Reference: {r.reference}.", "",
                  f"Tolerance: {r.tolerance}.", ""]
        if r.notes:
            lines += [r.notes, ""]
        if r.rows:
            lines += ["| quantity | vehsim | reference | error | tolerance | pass |", "|---|---|---|---|---|---|"]
            for row in r.rows:
                p = "" if row.passed is None else ("PASS" if row.passed else "FAIL")
                lines.append(f"| {row.quantity} | {_fmt(row.measured)} | {_fmt(row.reference)} | {_fmt(row.error)} "
                             f"| {row.tolerance} | {p} |")
        for p in r.plots:
            lines += ["", f"![{p.stem}]({p.name})"]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def main(out_dir: Path, quick: bool = False) -> int:
    """Run the suite, write ``out_dir/report.md`` and the PNG plots; 0 if every check passes."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = run_suite(quick, out_dir)
    write_report(results, out_dir, quick, time.perf_counter() - t0)
    for r in results:
        print(f"{'PASS' if r.passed else 'FAIL'}  {r.name}  ({r.runtime:.1f} s)")
    return 0 if all(r.passed for r in results) else 1
