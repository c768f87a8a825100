"""Seed 000 eq 32: build the stability band table of a bundled vehicle's ECU model
(controllers.yaw.stability_region: phase portraits of the nonlinear 2-DOF model, two parallel
lines fitted), print it and save it as .npz; also fills the cache the three_step plug-in reads.

    python scenarios/stability_region_table.py --vehicle seed000_ev --out region.npz
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from controllers.yaw.stability_region import LateralModel, cache_path, save_table, stability_table
from vehsim.calibration import MagicFormulaTyre, calibration_of, load_vehicle, resolve_tyre


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicle", default="seed000_ev", help="bundled vehicle name or .toml path")
    ap.add_argument("--out", help=".npz file for the table (default: only the cache)")
    args = ap.parse_args(argv)
    vehicle = load_vehicle(args.vehicle)
    cal = calibration_of(vehicle, MagicFormulaTyre.from_tir(resolve_tyre(vehicle.wheel.tyre, vehicle.source)))
    start = time.perf_counter()
    table = stability_table(LateralModel.from_calibration(cal))
    print(f"{args.vehicle}: {table.slope.size} conditions in {time.perf_counter() - start:.1f} s; "
          f"per (mu, vx): delta_f [deg]: A [1/s] [B1, B2] [rad/s]")
    for k, m in enumerate(table.mu):
        for i, v in enumerate(table.vx):
            row = "  ".join(f"{math.degrees(d):+.0f}: {table.slope[i, j, k]:4.1f} [{table.lower[i, j, k]:+.2f}, "
                            f"{table.upper[i, j, k]:+.2f}]" for j, d in enumerate(table.delta) if d >= 0)
            print(f"mu {m:.1f} vx {v:4.0f}  {row}")
    save_table(table, cache_path(cal))
    if args.out:
        save_table(table, Path(args.out))
    print(f"cache: {cache_path(cal)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
