"""What a new process costs before it simulates: the command line's start-up, a bad input's
error, the first run after an install (kernels compiled) and a warm process's first step.

    python benchmarks/startup.py [--json] [--repeats 3] [--cold]

Each figure is the wall time of a fresh interpreter (median of ``--repeats``):

* ``vehsim --help``, ``vehsim list`` (plug-in descriptions from their cache, built once after
  any change: ``vehsim.plugin_index``), and two bad inputs (a scenario that does not exist, a
  value out of range) up to their error message;
* a warm process's first step: import, load ``step_steer``, build the plant and run one step
  (compiled kernels loaded from the cache), and the same with ``vehsim run`` writing its files;
* ``--cold``: the first run after an install, ``vehsim run step_steer`` with empty kernel and
  plug-in caches (a temporary ``NUMBA_CACHE_DIR`` and ``XDG_CACHE_HOME``), once.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

FIRST_STEP = ("import vehsim\nfrom vehsim.paths import resolve_scenario\n"
              "sc = vehsim.load_scenario(resolve_scenario('step_steer'), duration=0.001, **{'output.rrd': False})\n"
              "assert vehsim.run(sc).ok")


def wall(cmd: list[str], env: dict | None = None, ok_codes=(0,)) -> float:
    """Wall time [s] of ``cmd`` in a fresh process."""
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, env=env or os.environ.copy())
    elapsed = time.perf_counter() - t0
    if done.returncode not in ok_codes:
        raise RuntimeError(f"{cmd}: exit {done.returncode}: {done.stderr.decode()[-400:]}")
    return elapsed


def measure(repeats: int, cold: bool) -> dict:
    vehsim = [sys.executable, "-m", "vehsim"]
    out = tempfile.mkdtemp(prefix="vehsim-startup-")
    cases = {
        "help_s": (vehsim + ["--help"], (0,)),
        "list_s": (vehsim + ["list"], (0,)),
        "bad_input_missing_file_s": (vehsim + ["run", "no_such_scenario.toml"], (2,)),
        "bad_input_out_of_range_s": (vehsim + ["run", "step_steer", "--set", "duration=-1"], (2,)),
        "warm_first_step_s": ([sys.executable, "-c", FIRST_STEP], (0,)),
        "warm_run_0p01s_with_files_s": (vehsim + ["run", "step_steer", "--duration", "0.01", "--quiet",
                                                  "--out", os.path.join(out, "warm")], (0,)),
    }
    for cmd, codes in cases.values():
        wall(cmd, ok_codes=codes)              # caches built, files in the page cache
    result = {key: round(statistics.median(wall(cmd, ok_codes=codes) for _ in range(repeats)), 2)
              for key, (cmd, codes) in cases.items()}
    if cold:
        with tempfile.TemporaryDirectory() as empty:
            env = os.environ | {"NUMBA_CACHE_DIR": empty, "XDG_CACHE_HOME": empty}
            result["cold_first_run_s"] = round(wall(vehsim + ["run", "step_steer", "--quiet", "--out",
                                                              os.path.join(out, "cold")], env), 1)
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cold", action="store_true", help="also the first run with empty caches (about a minute)")
    args = ap.parse_args(argv)
    result = measure(args.repeats, args.cold)
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        for key, value in result.items():
            print(f"{key:32s} {value:8.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
