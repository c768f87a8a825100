"""``python -m vehsim.validate [--out DIR] [--quick]``: the suite without the vehsim CLI."""

import argparse
from pathlib import Path

from vehsim.validate.report import main

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description="vehsim validation suite")
    ap.add_argument("--out", default="runs/validate")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    raise SystemExit(main(Path(a.out), a.quick))
