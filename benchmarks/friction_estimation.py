"""Cost of the friction estimators (seed 000): microseconds per update of each, and the
real-time factor of a DLC with the IMM-AUKF at 100 Hz against the same run without it.

    python benchmarks/friction_estimation.py [--json]

Everything in one process, after a warm-up run each (kernels compiled, imports done), so the
ratios compare like with like on a machine whose speed drifts between minutes.
"""

from __future__ import annotations

import argparse
import json
import sys

import vehsim
from vehsim.bench import update_cost
from vehsim.paths import SCENARIOS_DIR


def _timed(name: str, stack: str | None, repeats: int = 2):
    """The best of ``repeats`` runs of ``name`` (with ``stack`` in place of its passthrough)."""
    sc = vehsim.load_scenario(SCENARIOS_DIR / f"{name}.toml", **{"output.rrd": False},
                              **({"stack": stack} if stack else {}))
    vehsim.run(sc)                                  # warm-up
    runs = [vehsim.run(sc) for _ in range(repeats)]
    best = min(runs, key=lambda r: r.wall_time)
    return best, float(best["t"][-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    res, _ = _timed("friction_estimation_mu_step", None, repeats=1)
    per_update = {pid: update_cost(res, pid) for pid in ("kalman", "slip", "ukf", "aukf", "imm")}
    rtf = {}
    for label, stack in (("passthrough", None), ("speed estimation stack", "speed_estimation"),
                         ("IMM-AUKF on the chain", "friction_imm")):
        r, simulated = _timed("dlc_72_mu0p8", stack)
        rtf[label] = round(simulated / r.wall_time, 1)
    out = {"us_per_update": per_update, "dlc_72_mu0p8_real_time_factor": rtf,
           "imm_rtf_ratio_to_passthrough": round(rtf["IMM-AUKF on the chain"] / rtf["passthrough"], 3)}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print("friction estimators, us per update (friction_estimation_mu_step, all at 100 Hz):")
        for pid, v in per_update.items():
            print(f"  {pid:8s} mean {v['mean_us']:8.1f}  median {v['median_us']:8.1f}")
        print("real-time factor of dlc_72_mu0p8 (9 s, 1 kHz physics, estimators at 100 Hz):")
        for label, v in rtf.items():
            print(f"  {label:24s} {v:6.1f}x")
        print(f"  IMM run / passthrough run: {out['imm_rtf_ratio_to_passthrough']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
