"""Cost of the traction and ABS controllers and the slip-rate estimator, and the real-time
factor of their stacks (every plug-in at 1 kHz, one slip controller per wheel).

    python benchmarks/traction_control.py [--json] [--duration 6]

* Per update [us] of every plug-in of the traction stacks (vehsim.bench.update_cost: the
  median over its updates and the run's mean), in the launch on ice (MTTE, MFC, slip control
  on the slip-rate estimate) and the stop from 100 km/h (slip-target ABS, threshold ABS).
* Each run's real-time factor, against the uncontrolled run of the same manoeuvre (the
  pass-through at 100 Hz) in the same process; the issue's target is 30 x real time with the
  four wheels' slip controllers at 1 kHz.
* The ECU harness per tick at 1 kHz (:func:`vehsim.bench.harness_bench` on the launch on
  ice: driver and pass-through at 1 kHz against 10 Hz, the plug-ins' own compute taken out)
  and its ratio to the plant step of the same runs.

Every run is warmed once and then timed; the ratios come from one process on a machine whose
speed drifts between minutes.
"""

from __future__ import annotations

import argparse
import json
import sys

import vehsim
from vehsim.bench import harness_bench, update_cost
from vehsim.paths import SCENARIOS_DIR

RUNS = (("launch on ice, uncontrolled", "launch_ice"), ("MTTE", "launch_ice_mtte"),
        ("MFC", "launch_ice_mfc"), ("slip control + slip-rate estimate", "launch_ice_slip"),
        ("stop from 100 km/h, locked", "abs_braking_100_locked"), ("slip-target ABS", "abs_braking_100"),
        ("threshold ABS", "abs_braking_100_threshold"))


def timed(name: str, duration: float, **overrides):
    sc = vehsim.load_scenario(SCENARIOS_DIR / f"{name}.toml", **{"output.rrd": False, "duration": duration} | overrides)
    vehsim.run(sc)                                       # warm: kernels, imports, tables
    return sc, vehsim.run(sc)


def run_costs(duration: float) -> list[dict]:
    rows = []
    for label, name in RUNS:
        sc, res = timed(name, duration)
        rows.append({"run": label, "scenario": name,
                     "real_time_factor": round(duration / res.wall_time, 1),
                     "per_update": {pid: update_cost(res, pid) for pid in res.ecu_timing}})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--duration", type=float, default=6.0, help="s simulated per run")
    args = ap.parse_args(argv)
    runs, tick = run_costs(args.duration), harness_bench(SCENARIOS_DIR / "launch_ice.toml", args.duration)
    if args.json:
        print(json.dumps({"runs": runs, "harness": tick}, indent=1))
        return 0
    base = {r["scenario"]: r["real_time_factor"] for r in runs}
    for r in runs:
        ref = base["launch_ice" if r["scenario"].startswith("launch") else "abs_braking_100_locked"]
        print(f"{r['run']}: real-time factor {r['real_time_factor']:.1f} ({r['real_time_factor'] / ref:.2f} x "
              f"the uncontrolled run's {ref:.1f})")
        for pid, c in r["per_update"].items():
            print(f"    {pid:14s} {c['median_us']:8.1f} us median, {c['mean_us']:8.1f} us mean per update at "
                  f"{c['rate_hz']:.0f} Hz")
    print(f"ECU harness per 1 kHz tick (vehsim.bench.harness_bench): {tick['ecu_tick_us']} us beyond the plug-ins' "
          f"own {tick['ecu_tick_plugins_us']} us ({tick['ecu_tick_ratio']} x the {tick['ecu_tick_plant_step_us']} us "
          f"plant step of the same runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
