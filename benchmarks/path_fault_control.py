"""Cost of seed 003's controllers and estimators, and the real-time factor of their stacks,
in process and with the ECU over UDP.

    python benchmarks/path_fault_control.py [--json]

* Per update [us] of every plug-in of the seed003_* stacks (vehsim.bench.update_cost: the median
  over its updates and the run's mean), measured on the mu 0.3 DLC without fault and with M4
  lost, and each run's real-time factor against the uncontrolled run in the same process.
* The MPC layer's compute time per step (``ecu.mpc.compute_us``: linearise .. QP and its reference; mean, p99) and
  the ECU's compute per 10 ms tick (all plug-ins summed: mean, p99, max) with its margin to the
  seed's 10 ms period (its Raspberry Pi 4B ran the controller at that rate).
* The same no-fault MPC + SOSMC run with the ECU in a child process over UDP, lock-step: its
  real-time factor and the round trip per frame (mean, p99).
* Per call [us]: one LTV-MPC step (eqs 10-15, Np 25, Nc 5), the fault-tolerant allocation's
  closed form and its OSQP problem with active bounds, the super-twisting law with the DOB.

Every run is warmed once and then timed; the ratios come from one process on a machine whose
speed drifts between minutes.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

import vehsim
from controllers.allocation.fault_tolerant import FaultTolerantQP, effectiveness, objective, unconstrained_allocation
from controllers.path.ltv_mpc import MpcBounds, MpcModel, MpcQP, MpcWeights, mpc_step
from controllers.yaw.sosmc import DisturbanceObserver, SuperTwisting
from vehsim.bench import held_updates, per_call, tick_compute_us, update_cost
from vehsim.paths import SCENARIOS_DIR

RUNS = (("uncontrolled (dlc_72_mu0p3)", "dlc_72_mu0p3"), ("seed003_mpc", "dlc_72_mu0p3_mpc"),
        ("seed003_mpc_fosmc", "dlc_72_mu0p3_fosmc"), ("seed003_mpc_sosmc", "dlc_72_mu0p3_sosmc"),
        ("seed003_mpc_sosmc, M4 lost", "dlc_mu0p3_fault_m4_sosmc"))
TICK = 0.01     # s: the stacks' rate (100 Hz)


def tick_compute(res) -> dict:
    """Summed compute time of every plug-in per ECU tick [us] (all run at 100 Hz)."""
    total = tick_compute_us(res, TICK)
    return {"mean_us": round(float(np.mean(total))), "p99_us": round(float(np.percentile(total, 99))),
            "max_us": round(float(np.max(total))),
            "margin_to_10ms_at_p99": round(1.0 - float(np.percentile(total, 99)) / (TICK * 1e6), 2)}


def run_costs() -> list[dict]:
    rows = []
    for label, name in RUNS:
        sc = vehsim.load_scenario(SCENARIOS_DIR / f"{name}.toml", **{"output.rrd": False})
        vehsim.run(sc)                                   # warm
        res = vehsim.run(sc)
        row = {"run": label, "real_time_factor": round(float(res.metrics["real_time_factor"]["value"]), 2),
               "per_update": {pid: update_cost(res, pid) for pid in res.ecu_timing}}
        if "ecu.mpc.compute_us" in res.channels:
            solve = held_updates(res["ecu.mpc.compute_us"])
            row["mpc_solve_us"] = {"mean": round(float(np.mean(solve))), "p99": round(float(np.percentile(solve, 99)))}
            row["ecu_tick"] = tick_compute(res)
        rows.append(row)
    return rows


def udp_lockstep() -> dict:
    sc = vehsim.load_scenario(SCENARIOS_DIR / "dlc_72_mu0p3_sosmc.toml", **{"output.rrd": False})
    res = vehsim.run(sc, ecu="udp")
    link = res.metrics["ecu_link"]
    return {"real_time_factor": round(float(res.metrics["real_time_factor"]["value"]), 2),
            "round_trip_us": {k: round(v) for k, v in link["rtt_us"].items()},
            "round_trip_minus_compute_us": {k: round(v) for k, v in link["rtt_minus_compute_us"].items()}}


def kernel_costs(calls: int = 1000) -> dict:
    sc = vehsim.load_scenario(SCENARIOS_DIR / "dlc_72_mu0p3_sosmc.toml")
    model = MpcModel.from_calibration(sc.calibration)
    qp = MpcQP(5, 25, eps=1e-6, polishing=False)
    x = np.array([0.1, 20.0, 0.02, 0.05, 0.0, 0.3])
    ref = np.zeros(50)
    ref[1::2] = np.linspace(0.3, 1.5, 25)
    w, b = MpcWeights(), MpcBounds()
    eta = np.array([1.0, 1.0, 1.0, 0.0])
    fz, mu = np.array([4600.0, 4000.0, 4300.0, 3700.0]), np.full(4, 0.3)
    bmat = effectiveness(eta, 1.565, 1.565, 0.32)
    q, btw = objective(eta, mu, fz, 0.32, bmat, (1e4, 1e4))
    v, lo, hi = np.array([400.0, 3000.0]), np.full(4, -300.0), np.full(4, 300.0)
    alloc = FaultTolerantQP()
    st, dob = SuperTwisting(6.0, 20.0), DisturbanceObserver(20.0)

    def twisting():
        dob.advance(0.01, 1 / 3408.1, 500.0, 0.01)
        return st.control(0.01, dob.estimate(0.01), 1 / 3408.1, 0.01)

    return {"mpc_step_us": round(per_call(lambda: mpc_step(x, 0.0, ref, model, w, b, 25, 5, 0.05, qp), calls), 1),
            "allocation_closed_form_us": round(per_call(lambda: unconstrained_allocation(v, q, btw), calls), 1),
            "allocation_osqp_bounded_us": round(per_call(lambda: alloc.solve(v, q, btw, lo, hi), calls), 1),
            "super_twisting_with_dob_us": round(per_call(twisting, calls), 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    runs, udp, kernels = run_costs(), udp_lockstep(), kernel_costs()
    if args.json:
        print(json.dumps({"runs": runs, "udp_lockstep": udp, "kernels": kernels}, indent=1))
        return 0
    base = runs[0]["real_time_factor"]
    for r in runs:
        print(f"{r['run']}: real-time factor {r['real_time_factor']:.2f} ({r['real_time_factor'] / base:.2f} x the "
              f"uncontrolled run's {base:.2f})")
        for pid, c in r["per_update"].items():
            print(f"    {pid:12s} {c['median_us']:8.1f} us median, {c['mean_us']:8.1f} us mean per update at "
                  f"{c['rate_hz']:.0f} Hz")
        if "mpc_solve_us" in r:
            print(f"    MPC solve per step: mean {r['mpc_solve_us']['mean']} us, p99 {r['mpc_solve_us']['p99']} us; "
                  f"ECU per 10 ms tick: {r['ecu_tick']}")
    print(f"MPC + SOSMC over UDP, lock-step: real-time factor {udp['real_time_factor']:.2f}, round trip "
          f"{udp['round_trip_us']} us, minus the ECU's compute {udp['round_trip_minus_compute_us']} us")
    print("per call: " + ", ".join(f"{k} {v:.1f}" for k, v in kernels.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
