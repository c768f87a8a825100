"""Soak run: memory over a long simulation (default: scenarios/soak_dlc_loop.toml, 1 h).

    python benchmarks/soak.py [--duration S] [--out DIR] [--scenario S]

Runs the scenario through ``vehsim.run`` (outputs written; the record streams to disk as any
long run's does) and samples the process's resident memory every ``--every`` s of simulated
time, at the sensor sampling of an ECU tick (the benchmark wraps ``SensorSuite.sample``):
VmRSS, and its anonymous part RssAnon (what needs RAM; the rest is mapped files the kernel
can drop). Prints, and writes to DIR/soak.json: the peak (ru_maxrss, writing included),
memory at 1, 5, 15, 30, 60 min of simulated time, and the growth rate of RssAnon after the
first 5 min [MB per simulated hour].
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from pathlib import Path

import numpy as np

import vehsim
from vehsim import sim
from vehsim.paths import resolve_scenario


def _memory_mb() -> tuple[float, float]:
    fields = dict(line.split(":", 1) for line in Path("/proc/self/status").read_text().splitlines() if ":" in line)
    return int(fields["VmRSS"].split()[0]) / 1024, int(fields["RssAnon"].split()[0]) / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="soak_dlc_loop")
    ap.add_argument("--duration", type=float, default=3600.0, help="simulated s")
    ap.add_argument("--out", default="runs/soak")
    ap.add_argument("--every", type=float, default=10.0, help="simulated s between memory samples")
    args = ap.parse_args()

    scenario = vehsim.load_scenario(resolve_scenario(args.scenario), duration=args.duration)
    samples: list[tuple[float, float, float]] = []
    original = sim.SensorSuite.sample

    def sample(self, k, rec, swa, base=0):
        t = k * self.dt
        if not samples or t >= samples[-1][0] + args.every:
            samples.append((t, *_memory_mb()))
        return original(self, k, rec, swa, base)

    sim.SensorSuite.sample = sample
    t0 = time.perf_counter()
    result = vehsim.run(scenario, args.out)
    total_wall = time.perf_counter() - t0
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    t = np.array([s[0] for s in samples])
    rss, anon = np.array([s[1] for s in samples]), np.array([s[2] for s in samples])
    marks = {f"{m} min": {"rss_mb": round(float(rss[j]), 1), "anon_mb": round(float(anon[j]), 1)}
             for m in (1, 5, 15, 30, 60) if m * 60 <= t[-1] + args.every
             for j in [int(np.argmin(np.abs(t - m * 60)))]}
    late = t >= 300.0
    slope = float(np.polyfit(t[late] / 3600.0, anon[late], 1)[0]) if late.sum() > 3 else float("nan")
    sim_s = result.metrics["simulated_time"]["value"]
    report = {
        "scenario": scenario.name, "status": result.status, "failure": result.failure,
        "simulated_s": sim_s, "loop_wall_s": round(result.wall_time, 1),
        "real_time_factor": round(sim_s / result.wall_time, 2), "total_wall_s": round(total_wall, 1),
        "peak_rss_mb": round(peak_mb, 1), "anon_mb_max_during_run": round(float(anon.max()), 1),
        "anon_mb_first_sample": round(float(anon[0]), 1), "memory_at": marks,
        "anon_growth_after_5_min_mb_per_sim_hour": round(slope, 1),
        "outputs": {k: str(v) for k, v in result.paths.items()},
    }
    (Path(args.out) / "soak.json").write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
