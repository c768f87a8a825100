"""Shared test paths: the checkout, the reference folder beside it, the scenarios."""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# the reference folder beside the checkout; VEHSIM_SHARED points elsewhere (a worktree)
SHARED = Path(os.environ.get("VEHSIM_SHARED") or REPO.parent / "shared")
SCENARIOS = REPO / "scenarios"



def plugin_context(vehicle: str = "seed000_ev", period: float = 0.01, seed: int = 0, track=None,
                   plugin_id: str = "test", road_mu: float | None = None):
    """A PluginContext calibrated with a bundled vehicle and its own tyre (for unit tests);
    ``road_mu``: the road friction the ECU is told (``[ecu] road_mu``)."""
    from vehsim.calibration import calibration_of
    from vehsim.ecu_api import PluginContext
    from vehsim.paths import resolve_tyre
    from vehsim.tyre.magic_formula import MagicFormulaTyre
    from vehsim.vehicle import load_vehicle

    veh = load_vehicle(vehicle)
    cal = calibration_of(veh, MagicFormulaTyre.from_tir(resolve_tyre(veh.wheel.tyre)), road_mu=road_mu)
    return PluginContext(cal, period, seed, track, plugin_id)


def recorded_frames(res, period: float = 0.01):
    """(index, SensorFrame) every ``period`` [s] from a run's recorded ``sensor.*`` channels:
    the frames the ECU saw, to replay them through a plug-in offline."""
    import numpy as np

    from vehsim.ecu_api import SensorFrame

    wheels = ("fl", "fr", "rl", "rr")
    col = {q: np.column_stack([res[f"sensor.{q}_{w}"] for w in wheels])
           for q in ("wheel_speed", "wheel_accel", "steer", "motor_torque", "brake_pressure")}
    t = res["t"]
    step = int(round(period / (t[1] - t[0])))
    for i in range(step, len(t), step):
        yield i, SensorFrame(t=t[i], accel=np.array([res["sensor.ax"][i], res["sensor.ay"][i], res["sensor.az"][i]]),
                             gyro=np.array([res["sensor.roll_rate"][i], res["sensor.pitch_rate"][i],
                                            res["sensor.yaw_rate"][i]]),
                             wheel_speed=col["wheel_speed"][i], wheel_accel=col["wheel_accel"][i],
                             steer=col["steer"][i], steering_wheel_angle=res["sensor.steering_wheel_angle"][i],
                             motor_torque=col["motor_torque"][i], brake_pressure=col["brake_pressure"][i])
