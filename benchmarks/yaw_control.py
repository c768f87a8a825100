"""Cost of the yaw-stability controllers (seeds 000, 001) and the real-time factor of their stacks.

    python benchmarks/yaw_control.py [--json]

* Per update [us] of every plug-in of each bundled stack, measured in a run of a case that
  exercises it (vehsim.bench.update_cost: the median over its updates and the run's mean):
  yaw_three_step and yaw_smc on dlc_72_mu0p5, their *_estimated_mu variants (with the IMM-AUKF),
  fuzzy_dyc on split_mu_braking; and each run's real-time factor against the uncontrolled run
  of the same case in the same process (the ratio is what the stack costs); the real-time
  factor is the run's own (its loop's wall time, without the metrics computed after it).
* The stack the issue names, estimator + three-step + QP allocation at 100 Hz, with the EKF on
  its planar model (the bundled tuning) and on the single-track model (the seed's).
* Per call [us]: the allocation's closed form (eqs 43-45), the persistent OSQP problem with
  active bounds, the same QP through qpsolvers built afresh, and the three-step law (eqs 39-41).

Every run is warmed once (kernels, rule surfaces, the stability-region table) and then timed;
the ratios come from one process on a machine whose speed drifts between minutes.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

import vehsim
from controllers.allocation.workload import (WorkloadQP, analytic_allocation, constraint_matrix, qp_allocation,
                                             workload_weights)
from controllers.common.bicycle import BicycleModel
from controllers.yaw.three_step import ThreeStepGains, three_step
from vehsim.bench import per_call, update_cost
from vehsim.paths import SCENARIOS_DIR

# label, scenario, overrides
RUNS = (("uncontrolled (dlc_72_mu0p5)", "dlc_72_mu0p5", {}),
        ("yaw_three_step (oracle mu)", "dlc_72_mu0p5_three_step", {}),
        ("yaw_three_step, single-track EKF", "dlc_72_mu0p5_three_step",
         {"estimators[1].options.model": "single_track"}),
        ("yaw_three_step_estimated_mu", "dlc_72_mu0p5_three_step",
         {"stack": "yaw_three_step_estimated_mu", "ecu.road_mu": None}),
        ("yaw_smc (oracle mu)", "dlc_72_mu0p5_smc", {}),
        ("yaw_smc_estimated_mu", "dlc_72_mu0p5_smc", {"stack": "yaw_smc_estimated_mu", "ecu.road_mu": None}),
        ("uncontrolled (split_mu_braking)", "split_mu_braking", {}),
        ("fuzzy_dyc (split_mu_braking_fuzzy)", "split_mu_braking_fuzzy", {}))


def run_costs() -> list[dict]:
    rows = []
    for label, name, overrides in RUNS:
        sc = vehsim.load_scenario(SCENARIOS_DIR / f"{name}.toml", **{"output.rrd": False, **overrides})
        vehsim.run(sc)                                   # warm
        res = vehsim.run(sc)
        # the run's own figure: simulated time over the wall time of its loop (not the metrics after it)
        rows.append({"run": label, "real_time_factor": round(float(res.metrics["real_time_factor"]["value"]), 2),
                     "per_update": {pid: update_cost(res, pid) for pid in res.ecu_timing}})
    return rows


def kernel_costs(calls: int = 2000) -> dict:
    """us per call of the allocation's solvers and the three-step law (seed000_ev-like data)."""
    a = constraint_matrix(1.675, 1.675, 0.325, 0.03, 0.01)
    fz = np.array([4200.0, 4800.0, 2200.0, 2700.0])
    mu = np.full(4, 0.5)
    w = workload_weights(mu, fz, 0.325)
    grip = mu * fz * 0.325
    lo, hi = -0.6 * grip, 0.6 * grip                   # tight enough that the bounds are active
    qp = WorkloadQP()
    bike = BicycleModel(1412.0, 1536.7, 1.015, 1.895, 1.1e5, 1.2e5)
    gains = ThreeStepGains(8.0, 16.0, 12.0, 36.0)
    return {"analytic_allocation_us": round(per_call(lambda: analytic_allocation(800.0, 900.0, w, a), calls), 1),
            "osqp_persistent_bounded_us": round(per_call(lambda: qp.solve(800.0, 900.0, w, a, lo, hi), calls), 1),
            "qpsolvers_afresh_us": round(per_call(lambda: qp_allocation(800.0, 900.0, w, a, lo, hi), calls // 10), 1),
            "three_step_law_us": round(per_call(lambda: three_step(0.01, 0.2, (0.0, 0.21), (0.0, 0.1), (0.0, 0.0),
                                                                   2500.0, 20.0, bike, gains), calls), 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    runs, kernels = run_costs(), kernel_costs()
    base = {r["run"]: r["real_time_factor"] for r in runs if r["run"].startswith("uncontrolled")}
    if args.json:
        print(json.dumps({"runs": runs, "kernels": kernels}, indent=1))
        return 0
    for r in runs:
        ref = base["uncontrolled (split_mu_braking)"] if "split" in r["run"] else base["uncontrolled (dlc_72_mu0p5)"]
        print(f"{r['run']}: real-time factor {r['real_time_factor']:.1f} ({r['real_time_factor'] / ref:.2f} x the "
              f"uncontrolled run's {ref:.1f})")
        for pid, c in r["per_update"].items():
            print(f"    {pid:12s} {c['median_us']:8.1f} us median, {c['mean_us']:8.1f} us mean per update at {c['rate_hz']:.0f} Hz")
    print("per call: " + ", ".join(f"{k} {v:.1f}" for k, v in kernels.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
