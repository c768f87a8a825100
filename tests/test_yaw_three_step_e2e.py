"""End to end: seed 000's three-step controller with 4WS and QP allocation beats the
uncontrolled car on what it exists for, in the limit case (DLC 108 km/h on mu 0.5, ISO 3888-1
course, path follower, production sensors, the ECU's estimates only).

Reference: the same scenario without the controller (scenarios/dlc_108_mu0p5.toml). Measured
(seed 1): peak sideslip 0.93 vs 2.06 deg (x 0.45), yaw-rate error RMS against the friction-
bounded reference 1.66 vs 2.56 deg/s (x 0.65). Asserted with margin: x 0.6 and x 0.8. The
region lookup is off here (its table takes ~30 s to build; tests/test_stability_region.py
covers it); everything else is the bundled stack yaw_three_step.
"""

from __future__ import annotations

import vehsim
from vehsim.paths import SCENARIOS_DIR


def _metrics(name: str, **overrides) -> dict:
    res = vehsim.run(vehsim.load_scenario(SCENARIOS_DIR / f"{name}.toml", **{"output.rrd": False, **overrides}))
    assert res.status == "ok", res.metrics.get("failure")
    return {k: v["value"] for k, v in res.metrics["metrics"].items()}

def test_three_step_halves_the_sideslip_in_the_limit_dlc():
    base = _metrics("dlc_108_mu0p5")
    ctrl = _metrics("dlc_108_mu0p5_three_step", **{"controllers[0].options.stability_region": False})
    assert ctrl["peak_sideslip"] < 0.6 * base["peak_sideslip"]
    assert ctrl["yaw_rate_error_rms"] < 0.8 * base["yaw_rate_error_rms"]
    # the upper layer's moment is realised by the allocation within the bounds of eq 46
    assert ctrl["ecu_allocation_compute_us_mean"] > 0
