"""What run.rrd costs a run: the 20 s step steer (the figure ``vehsim bench`` reports) and the
bundled review scenarios at their own durations, with and without run.rrd in alternating
rounds (``vehsim.bench.recording_bench``); prints JSON.

    python benchmarks/recording.py [--rounds 5]

``rrd_added_s``: what the recording adds to the run's wall time (it is written on a thread
beside the Parquet files); ``rrd_write_s``: the writer's own time on that thread;
``rrd_share_of_run``: added / the whole run's wall time.
"""

import argparse
import json

from vehsim.bench import recording_bench
from vehsim.paths import resolve_scenario

CASES = (("step_steer", 20.0), ("split_mu_braking", None), ("iso3888_1", None), ("dlc_mu0p3_fault_m4", None))

if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    out = {}
    for name, duration in CASES:
        path = resolve_scenario(name)
        if duration is None:
            import vehsim
            duration = vehsim.load_scenario(path).file.duration
        out[name] = recording_bench(path, duration=duration, rounds=a.rounds)
    print(json.dumps(out, indent=2))
