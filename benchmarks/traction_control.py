"""Cost of the traction and ABS controllers and the slip-rate estimator, and the real-time
factor of their stacks (every plug-in at 1 kHz, one slip controller per wheel).

    python benchmarks/traction_control.py [--json] [--duration 6]

* Per update [us] of every plug-in of the traction stacks (vehsim.bench.update_cost: the
  median over its updates and the run's mean), in the launch on ice (MTTE, MFC, slip control
  on the slip-rate estimate) and the stop from 100 km/h (slip-target ABS, threshold ABS).
* Each run's real-time factor, against the uncontrolled run of the same manoeuvre (the
  pass-through at 100 Hz) in the same process; the issue's target is 30 x real time with the
  four wheels' slip controllers at 1 kHz.
* The ECU harness per tick at 1 kHz: the pass-through alone at 1 kHz against 100 Hz, the
  wall time per extra tick minus the pass-through's own compute (sensor frame, bookkeeping,
  logging), and its ratio to the plant step of the same run.

Every run is warmed once and then timed; the ratios come from one process on a machine whose
speed drifts between minutes.
"""

from __future__ import annotations

import argparse
import json
import sys

import vehsim
from vehsim.bench import update_cost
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


def harness(duration: float) -> dict:
    """The ECU harness per tick at 1 kHz (module notes)."""
    _, slow = timed("launch_ice", duration)
    _, fast = timed("launch_ice", duration, **{"controller.options.rate_hz": 1000.0})
    steps = slow.channels["t"].size
    extra_ticks = steps - steps / 10
    own = update_cost(fast, "passthrough")["mean_us"]
    per_tick = (fast.wall_time - slow.wall_time) / extra_ticks * 1e6 - own
    plant_step = slow.wall_time / steps * 1e6       # the uncontrolled run's wall time per step
    return {"ecu_tick_us": round(per_tick, 1), "plant_step_us": round(plant_step, 1),
            "ecu_tick_ratio": round(per_tick / plant_step, 2),
            "real_time_factor_100hz": round(duration / slow.wall_time, 1),
            "real_time_factor_1khz": round(duration / fast.wall_time, 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--duration", type=float, default=6.0, help="s simulated per run")
    args = ap.parse_args(argv)
    runs, tick = run_costs(args.duration), harness(args.duration)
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
    print(f"ECU harness per 1 kHz tick: {tick['ecu_tick_us']} us beyond the plug-in ({tick['ecu_tick_ratio']} x the "
          f"run's {tick['plant_step_us']} us per plant step); pass-through at 100 Hz {tick['real_time_factor_100hz']} x, "
          f"at 1 kHz {tick['real_time_factor_1khz']} x real time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
