"""Shared test paths: the checkout, the reference folder beside it, the scenarios."""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# the reference folder beside the checkout; VEHSIM_SHARED points elsewhere (a worktree)
SHARED = Path(os.environ.get("VEHSIM_SHARED") or REPO.parent / "shared")
SCENARIOS = REPO / "scenarios"



def plugin_context(vehicle: str = "seed000_ev", period: float = 0.01, seed: int = 0, track=None,
                   plugin_id: str = "test"):
    """A PluginContext calibrated with a bundled vehicle and its own tyre (for unit tests)."""
    from vehsim.calibration import calibration_of
    from vehsim.ecu_api import PluginContext
    from vehsim.paths import resolve_tyre
    from vehsim.tyre.magic_formula import MagicFormulaTyre
    from vehsim.vehicle import load_vehicle

    veh = load_vehicle(vehicle)
    cal = calibration_of(veh, MagicFormulaTyre.from_tir(resolve_tyre(veh.wheel.tyre)))
    return PluginContext(cal, period, seed, track, plugin_id)
