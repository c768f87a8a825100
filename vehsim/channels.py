"""The channel contract: every recorded signal, its unit and meaning, defined once.

Parquet columns, Rerun entities, metrics and the README table all come from these lists.
SI units; angles in rad. Frames: world x, y, z (z up); chassis frame x forward, y left, z up.
The review plots show them in engineering units (:func:`display_unit`: deg, deg/s, g, km/h,
kN, bar, %, mm, rpm; the README table's "plotted in" column); the files stay SI.

Truth channels are written by the plant kernels at every physics step. ECU-side channels are
prefixed: ``sensor.<name>`` (what the sensors delivered), ``driver.<name>`` (driver demand),
``est.<id>.<name>`` (an estimator's outputs and internal signals), ``ctrl.<id>.<name>`` (a
controller layer's output and internal signals), ``cmd.<name>`` (the command the actuators
receive) and ``ecu.<id>.compute_us`` (each ECU plug-in's compute time per update, wall clock);
they are recorded at their plug-in's rate and held between updates, with the units the
plug-ins declare (``vehsim info --plugin NAME``; ``RunResult.units``). Derived channels are computed after the run
from the recorded ones and the scenario (``vehsim.derived``), at the physics rate.
"""

from __future__ import annotations

import math

WHEEL_SUFFIXES = ("fl", "fr", "rl", "rr")

# name, unit, description
BODY_CHANNELS: tuple[tuple[str, str, str], ...] = (
    ("t", "s", "simulation time"),
    ("x", "m", "world x of the vehicle CG"),
    ("y", "m", "world y of the vehicle CG"),
    ("z", "m", "world z of the vehicle CG"),
    ("roll", "rad", "chassis roll angle (Z-Y-X Euler, + right side down)"),
    ("pitch", "rad", "chassis pitch angle (Z-Y-X Euler, + nose down)"),
    ("yaw", "rad", "chassis yaw angle (Z-Y-X Euler)"),
    ("vx", "m/s", "CG velocity, chassis x"),
    ("vy", "m/s", "CG velocity, chassis y"),
    ("vz", "m/s", "CG velocity, chassis z"),
    ("roll_rate", "rad/s", "chassis angular velocity about chassis x"),
    ("pitch_rate", "rad/s", "chassis angular velocity about chassis y"),
    ("yaw_rate", "rad/s", "chassis angular velocity about chassis z (body axis: at roll phi it is about "
                          "cos(phi) of the heading rate; heading_rate is d yaw/dt)"),
    ("ax", "m/s^2", "CG acceleration, chassis x, gravity excluded"),
    ("ay", "m/s^2", "CG acceleration, chassis y (the rolled chassis frame), gravity excluded; ay_ground "
                    "is in the ground plane"),
    ("beta", "rad", "sideslip angle atan2(vy, vx) (near +-pi in reverse); 0 below 0.1 m/s"),
    ("speed", "m/s", "CG speed in the chassis x-y plane"),
    ("imu_fx", "m/s^2", "ideal IMU specific force (a - g), IMU frame x, at the IMU mount"),
    ("imu_fy", "m/s^2", "ideal IMU specific force, IMU frame y"),
    ("imu_fz", "m/s^2", "ideal IMU specific force, IMU frame z (+9.81 at rest)"),
    ("imu_wx", "rad/s", "ideal IMU angular rate about IMU x"),
    ("imu_wy", "rad/s", "ideal IMU angular rate about IMU y"),
    ("imu_wz", "rad/s", "ideal IMU angular rate about IMU z"),
)

# quantity, unit, description; one channel per wheel: <quantity>_<fl|fr|rl|rr>
WHEEL_CHANNELS: tuple[tuple[str, str, str], ...] = (
    ("omega", "rad/s", "wheel spin rate relative to its upright (+ rolling forward)"),
    ("kappa", "-", "longitudinal slip (omega Re - Vx) / Vx (ISO; |Vx| floored at VXLOW/10)"),
    ("alpha", "rad", "slip angle atan(Vy / |Vx|) (ISO: + when the wheel centre moves to its left)"),
    ("gamma", "rad", "inclination angle to the road normal (ISO: + wheel top to the right)"),
    ("fx", "N", "tyre longitudinal force in the wheel frame on the road plane"),
    ("fy", "N", "tyre lateral force in the wheel frame on the road plane"),
    ("fz", "N", "tyre vertical force, >= 0"),
    ("mx", "N m", "overturning moment"),
    ("my", "N m", "rolling-resistance moment"),
    ("mz", "N m", "self-aligning moment"),
    ("re", "m", "effective rolling radius"),
    ("mu_road", "-", "road friction at the contact point"),
    ("steer", "rad", "road-wheel steer angle (+ to the left)"),
    ("susp_travel", "m", "suspension travel from design ride height (+ bump)"),
    ("torque_motor", "N m", "motor torque delivered at the wheel"),
    ("torque_cmd", "N m", "motor torque commanded at the wheel"),
    ("torque_brake", "N m", "friction-brake torque capacity (pressure x gain), >= 0"),
    ("brake_pressure", "bar", "brake pressure at the caliper"),
)

# name, unit, description; computed by vehsim.derived after the run
DERIVED_CHANNELS: tuple[tuple[str, str, str], ...] = (
    ("yaw_rate_ref", "rad/s", ("seed 000 friction-bounded reference yaw rate (eqs 29-31), from "
                               "cmd.steer_front (else steering-wheel angle / ratio), vx and the road mu at the start")),
    ("beta_rate", "rad/s", "d beta/dt, Savitzky-Golay derivative (order 2, 50 ms window; -3 dB at about 11 Hz)"),
    ("heading_rate", "rad/s", "d yaw/dt: the heading's rate about world z, from the body rates by the Z-Y-X "
                              "Euler kinematics (q sin(roll) + r cos(roll)) / cos(pitch)"),
    ("ax_ground", "m/s^2", "CG acceleration along the heading in the ground plane (world x-y), gravity "
                           "excluded: Savitzky-Golay derivative (50 ms) of the world velocity"),
    ("ay_ground", "m/s^2", "CG acceleration across the heading in the ground plane (+ left), as ax_ground"),
    ("fy_front", "N", "front axle lateral force: fy_fl + fy_fr (each in its wheel frame)"),
    ("fy_rear", "N", "rear axle lateral force: fy_rl + fy_rr"),
)


def wheel_channel(quantity: str, wheel: int) -> str:
    return f"{quantity}_{WHEEL_SUFFIXES[wheel]}"


TRUTH_NAMES: tuple[str, ...] = tuple(n for n, _, _ in BODY_CHANNELS) + tuple(
    wheel_channel(q, i) for q, _, _ in WHEEL_CHANNELS for i in range(4))
TRUTH_INDEX: dict[str, int] = {n: i for i, n in enumerate(TRUTH_NAMES)}
N_TRUTH = len(TRUTH_NAMES)


def wheel_base(quantity: str) -> int:
    """Index of ``<quantity>_fl``; the four wheels follow in order."""
    return TRUTH_INDEX[wheel_channel(quantity, 0)]


UNITS: dict[str, str] = {n: u for n, u, _ in BODY_CHANNELS + DERIVED_CHANNELS} | {
    wheel_channel(q, i): u for q, u, _ in WHEEL_CHANNELS for i in range(4)}


# What the review plots show (run.rrd, study.rrd): engineering units. The Parquet, metrics.json
# and every plug-in stay in the contract's SI units; only the plotted values are scaled.
GRAVITY = 9.80665  # m/s^2, standard gravity: 1 g on the plots
_DISPLAY_BY_UNIT: dict[str, tuple[str, float]] = {
    "rad": ("deg", 180.0 / math.pi),
    "rad/s": ("deg/s", 180.0 / math.pi),
    "rad/s^2": ("deg/s^2", 180.0 / math.pi),
    "m/s": ("km/h", 3.6),
    "m/s^2": ("g", 1.0 / GRAVITY),
    "N": ("kN", 1e-3),
    "Pa": ("bar", 1e-5),
}
# quantities read in their own units, whatever the SI unit says (base name, wheel suffix off)
_DISPLAY_BY_QUANTITY: dict[str, tuple[str, float]] = {
    "omega": ("rpm", 30.0 / math.pi),
    "wheel_speed": ("rpm", 30.0 / math.pi),
    "kappa": ("%", 100.0),
    "slip": ("%", 100.0),
    "susp_travel": ("mm", 1000.0),
    "re": ("mm", 1000.0),
}


def split_wheel(name: str) -> tuple[str, str | None]:
    """``"est.ukf.mu_sigma_fl"`` -> (``"est.ukf.mu_sigma"``, ``"fl"``); (name, None) without a wheel suffix."""
    for w in WHEEL_SUFFIXES:
        if name.endswith(f"_{w}"):
            return name[: -len(w) - 1], w
    return name, None


def display_unit(channel: str, unit: str | None = None) -> tuple[str, float]:
    """(unit, factor) a channel is plotted in: plotted value = factor x recorded (SI) value.
    ``unit``: the recorded unit (default the contract's; ECU-side channels give theirs)."""
    unit = UNITS.get(channel, "") if unit is None else unit
    base = split_wheel(channel.rsplit(".", 1)[-1])[0]
    if base in _DISPLAY_BY_QUANTITY and unit in ("rad/s", "-", "m", ""):
        return _DISPLAY_BY_QUANTITY[base]
    return _DISPLAY_BY_UNIT.get(unit, (unit, 1.0))


def estimate_truth_pairs(names) -> list[tuple[str, str]]:
    """(estimate, truth) channel pairs among ``names``: ``est.<id>.mu_<w>`` with the road's
    ``mu_road_<w>``, any other ``est.<id>.<name>`` with the truth channel ``<name>`` if recorded."""
    names = set(names)
    pairs = []
    for name in sorted(names):
        if not name.startswith("est."):
            continue
        base = name.rsplit(".", 1)[-1]
        truth = f"mu_road_{base[3:]}" if base.startswith("mu_") and base[3:] in WHEEL_SUFFIXES else base
        if truth in names and truth != "t":
            pairs.append((name, truth))
    return pairs


def markdown_table() -> str:
    """The README's channel table."""
    rows = ["| channel | unit | plotted in | meaning |", "|---|---|---|---|"]
    rows += [f"| `{n}` | {u} | {display_unit(n)[0]} | {d} |" for n, u, d in BODY_CHANNELS]
    rows += [f"| `{q}_fl fr rl rr` | {u} | {display_unit(q + '_fl')[0]} | {d} |" for q, u, d in WHEEL_CHANNELS]
    rows += [f"| `{n}` | {u} | {display_unit(n)[0]} | derived: {d} |" for n, u, d in DERIVED_CHANNELS]
    return "\n".join(rows)
