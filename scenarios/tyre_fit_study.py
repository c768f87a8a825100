"""Study: ``vehsim tyre fit`` with its default options -- accuracy, fit time, spread over seeds.

    python scenarios/tyre_fit_study.py [--out DIR] [--seeds 5] [--shared ../shared]

For each case the slip grid (:func:`vehsim.tyre.fit_data.slip_grid`: 0.5 / 1 / 1.5 FNOMIN,
kappa +-0.3, alpha +-12 deg, combined grid, zero camber) of a known tyre goes through
``vehsim tyre eval`` (the CSV it writes) and ``vehsim tyre fit`` with the defaults (generic start
ev_225_55R17, MF 6.1, 40 x 60 GA); the fitted curves are compared with the true ones on a denser
grid with two unseen loads (:func:`vehsim.tyre.fit_report.curve_errors`). Cases: MFeval's MF 6.1
example file (needs ../shared) and, as a different family, its MF 5.2 file fitted in the MF 6.1
form; without ../shared the bundled MF 5.2 book tyre stands in. Every case runs ``--seeds`` GA
seeds: the spread (min / max per group) and the wall time per fit are printed and written to
``DIR/tyre_fit_study.json`` and ``.md``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from vehsim.cli import main as vehsim
from vehsim.paths import MODELS_DIR
from vehsim.tyre.fit_data import slip_grid, write_columns_csv
from vehsim.tyre.fit_report import curve_errors
from vehsim.tyre.magic_formula import MagicFormulaTyre


def run_case(name: str, truth_path: Path, seeds: int, out: Path) -> dict:
    truth = MagicFormulaTyre.from_tir(truth_path)
    d = out / name
    grid = write_columns_csv(slip_grid(truth.fnomin, truth.longvl), d / "grid.csv")
    data = d / "data.csv"
    assert vehsim(["tyre", "eval", str(truth_path), "--inputs", str(grid), "--out", str(data)]) == 0
    runs = []
    for seed in range(seeds):
        tir = d / f"fit_seed{seed}.tir"
        t0 = time.perf_counter()
        assert vehsim(["tyre", "fit", str(data), "--out", str(tir), "--seed", str(seed), "--quiet"]) == 0
        seconds = time.perf_counter() - t0
        fit = json.loads((d / f"fit_seed{seed}_report" / "fit.json").read_text())
        errors = curve_errors(truth, MagicFormulaTyre.from_tir(tir).p)
        runs.append({"seed": seed, "wall_s": seconds, "fit_s": fit["seconds"], "curve_rms_pct": errors,
                     "data_rms_pct": {g["name"]: g["rms_pct_of_peak"] for g in fit["groups"]}})
        print(f"{name} seed {seed}: " + ", ".join(f"{k} {v:.3f} %" for k, v in errors.items())
              + f" of peak; fit {fit['seconds']:.1f} s (CLI {seconds:.1f} s)", flush=True)
    groups = list(runs[0]["curve_rms_pct"])
    spread = {g: {"min": min(r["curve_rms_pct"][g] for r in runs), "max": max(r["curve_rms_pct"][g] for r in runs),
                  "mean": float(np.mean([r["curve_rms_pct"][g] for r in runs]))} for g in groups}
    return {"case": name, "truth": str(truth_path), "runs": runs, "spread": spread,
            "fit_s": {"min": min(r["fit_s"] for r in runs), "max": max(r["fit_s"] for r in runs)},
            "wall_s": {"min": min(r["wall_s"] for r in runs), "max": max(r["wall_s"] for r in runs)}}


def markdown(cases: list[dict]) -> str:
    lines = ["| case | group | curve RMS, % of peak: min / mean / max over seeds | fit time [s] | CLI wall [s] |",
             "|---|---|---|---|---|"]
    for c in cases:
        for g, s in c["spread"].items():
            lines.append(f"| {c['case']} | {g} | {s['min']:.3f} / {s['mean']:.3f} / {s['max']:.3f} | "
                         f"{c['fit_s']['min']:.1f}-{c['fit_s']['max']:.1f} | "
                         f"{c['wall_s']['min']:.1f}-{c['wall_s']['max']:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/tyre_fit_study")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--shared", default=str(Path(__file__).resolve().parents[1].parent / "shared"))
    args = ap.parse_args()
    out = Path(args.out)
    ref = Path(args.shared) / "reference" / "mfeval"
    if (ref / "MagicFormula61_Parameters.tir").is_file():
        cases = [("mfeval_mf61", ref / "MagicFormula61_Parameters.tir"),
                 ("mfeval_mf52_in_mf61_form", ref / "MagicFormula52_Parameters.tir")]
    else:
        print(f"MFeval reference files not at {ref}: the bundled MF 5.2 book tyre only")
        cases = [("pacejka_205_60R15_in_mf61_form", MODELS_DIR / "tyres" / "pacejka_205_60R15.tir")]
    results = [run_case(name, path, args.seeds, out) for name, path in cases]
    (out / "tyre_fit_study.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "tyre_fit_study.md").write_text(markdown(results))
    print(markdown(results), end="")


if __name__ == "__main__":
    main()
