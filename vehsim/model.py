"""Build the MuJoCo model of a vehicle: ``models/car14.xml`` filled from a :class:`VehicleSpec`.

The template is edited with ``mujoco.MjSpec`` (positions, masses, inertias, springs, dampers,
travel limits, anti-roll bars, steer joints); nothing is generated as XML text.

Design ride height: with the car at rest on flat ground every suspension travel is zero and
the total CG is ``mass.cg_height`` above the ground. Each wheel centre then sits at the loaded
radius that carries its static load (the tyre's vertical force law inverted) and each
spring's ``springref`` preloads it with the sprung weight of its corner, so the car starts
in equilibrium.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from vehsim.errors import ConfigError
from vehsim.paths import CAR14_XML
from vehsim.tyre.magic_formula import MagicFormulaTyre, static_deflection
from vehsim.vehicle import GRAVITY, WHEEL_DIAMETRAL_SHARE, WHEELS, VehicleSpec

KNUCKLE_MASS = 1.0  # kg, the steered part between upright and wheel (part of the unsprung mass)
# Bump and rebound stops: a stiff, critically damped limit (time constant 5 ms).
STOP_SOLREF = (0.005, 1.0)


@dataclass(frozen=True)
class ModelIndex:
    """Addresses into MjModel/MjData arrays, resolved once after compilation."""

    chassis_body: int
    wheel_bodies: np.ndarray     # (4,) body ids
    knuckle_bodies: np.ndarray   # (4,) body ids
    susp_qpos: np.ndarray        # (4,) qpos addresses of suspension travel
    susp_dof: np.ndarray         # (4,) dof addresses
    spin_qpos: np.ndarray
    spin_dof: np.ndarray
    steer_eq: np.ndarray         # (4,) equality ids, -1 where the corner is not steered
    steer_qpos: np.ndarray       # (4,) qpos addresses, -1 where not steered
    clock_adr: int               # sensordata address of the clock (simulation time)
    cg_accel_adr: int            # sensordata address of the accelerometer at the design CG (3 values)
    accel_adr: int               # sensordata address of the IMU accelerometer (3 values)
    gyro_adr: int                # sensordata address of the IMU gyro (3 values)


@dataclass(frozen=True)
class Geometry:
    """Design-ride-height geometry in the chassis frame (origin at the total CG) [m]."""

    wheel_centres: np.ndarray    # (4, 3)
    static_loads: np.ndarray     # (4,) N
    sprung_cg: np.ndarray        # (3,)
    unloaded_radius: float


def body_box(vehicle: VehicleSpec) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Half sizes and centre (chassis frame) of the box drawn for the body [m]; 0.2 m clearance."""
    b = vehicle.body
    half = (b.length / 2, b.width / 2, b.height * 0.35)
    return half, (0.0, 0.0, 0.2 + half[2] - vehicle.mass.cg_height)


def corner_geometry(vehicle: VehicleSpec, tyre: MagicFormulaTyre) -> Geometry:
    """Wheel-centre positions and the sprung-mass CG that put the total CG at the spec's CG,
    each wheel centre at the loaded radius that carries its static load."""
    loads = vehicle.static_wheel_loads
    free_radius = tyre.unloaded_radius * tyre.param("Q_RE0")  # free-spinning radius at rest
    loaded_radius = np.array([free_radius - static_deflection(tyre, fz) for fz in loads])
    centres = np.column_stack([vehicle.wheel_xy, loaded_radius - vehicle.mass.cg_height])
    m_u = vehicle.unsprung_masses
    sprung_cg = -(m_u[:, None] * centres).sum(axis=0) / vehicle.mass.sprung
    return Geometry(centres, loads, sprung_cg, tyre.unloaded_radius)


def build_spec(vehicle: VehicleSpec, tyre: MagicFormulaTyre,
               timestep: float = 0.001, imu_position: tuple[float, float, float] = (0.0, 0.0, 0.0),
               stiff_suspension: bool = False) -> tuple[mujoco.MjSpec, Geometry]:
    """Return the edited MjSpec (not yet compiled) and the design geometry.

    ``stiff_suspension`` multiplies wheel rates by 1000 (and dampers to keep their damping
    ratio): a rigid-body car for comparisons with planar reference models.
    """
    geo = corner_geometry(vehicle, tyre)
    unloaded_radius = tyre.unloaded_radius
    spec = mujoco.MjSpec.from_file(str(CAR14_XML))
    spec.option.timestep = timestep
    spec.modelname = vehicle.name

    chassis = spec.body("chassis")
    chassis.pos = [0.0, 0.0, vehicle.mass.cg_height]
    chassis.mass = vehicle.mass.sprung
    chassis.ipos = geo.sprung_cg

    # Sprung-mass yaw inertia: the total Iz less what the corners contribute about the CG.
    m_u = vehicle.unsprung_masses
    w = vehicle.wheel
    wheel_izz = WHEEL_DIAMETRAL_SHARE * w.spin_inertia
    sprung_iz = vehicle.sprung_yaw_inertia
    if sprung_iz <= 0.1 * vehicle.mass.yaw_inertia:
        raise ConfigError(vehicle.source, "mass.yaw_inertia", vehicle.mass.yaw_inertia,
                          f"too small for the unsprung masses at the corners (they alone give "
                          f"{vehicle.corner_yaw_inertia:.0f} kg m^2)")
    chassis.inertia = [vehicle.mass.roll_inertia, vehicle.mass.pitch_inertia, sprung_iz]

    body_geom = spec.geom("body")
    half, centre = body_box(vehicle)
    body_geom.size = list(half)
    body_geom.pos = list(centre)
    spec.site("imu").pos = list(imu_position)

    k_scale = 1000.0 if stiff_suspension else 1.0
    for i, name in enumerate(WHEELS):
        axle = vehicle.suspension.front if i < 2 else vehicle.suspension.rear
        upright = spec.body(f"upright_{name}")
        upright.pos = geo.wheel_centres[i]
        upright.mass = m_u[i] - w.mass - KNUCKLE_MASS
        upright.inertia = [0.1, 0.1, 0.1]

        susp = spec.joint(f"susp_{name}")
        k = axle.wheel_rate * k_scale
        c = axle.damping * np.sqrt(k_scale)
        sprung_corner_load = geo.static_loads[i] - m_u[i] * GRAVITY
        susp.stiffness[0] = k
        susp.damping[0] = c
        # Spring force on the wheel is -k (q - springref): at q = 0 it must push the wheel
        # down with the corner's sprung weight.
        susp.springref = -sprung_corner_load / k
        susp.range = [-axle.rebound_travel, axle.bump_travel]
        susp.solref_limit = list(STOP_SOLREF)

        wheel = spec.body(f"wheel_{name}")
        wheel.mass = w.mass
        wheel.inertia = [wheel_izz, w.spin_inertia, wheel_izz]
        wheel.first_geom().size = [unloaded_radius, w.width / 2, 0]

    if not vehicle.steering.rear_steer:
        # A front-steered car: rear knuckles are welded to their uprights.
        for name in ("rl", "rr"):
            spec.delete(spec.equality(f"steer_{name}"))
            spec.delete(spec.joint(f"steer_{name}"))

    for axle_name, axle in (("front", vehicle.suspension.front), ("rear", vehicle.suspension.rear)):
        spec.tendon(f"arb_{axle_name}").stiffness[0] = axle.anti_roll * k_scale
    return spec, geo


def compile_model(spec: mujoco.MjSpec) -> tuple[mujoco.MjModel, ModelIndex]:
    model = spec.compile()
    return model, index_model(model)


def index_model(model: mujoco.MjModel) -> ModelIndex:
    def jnt(name):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        return j

    def body(name):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

    susp = [jnt(f"susp_{w}") for w in WHEELS]
    spin = [jnt(f"spin_{w}") for w in WHEELS]
    steer = [jnt(f"steer_{w}") for w in WHEELS]
    steer_eq = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"steer_{w}") for w in WHEELS]
    clock = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "clock")
    cg_acc = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "cg_acc")
    acc = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "imu_acc")
    gyro = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "imu_gyro")
    return ModelIndex(
        chassis_body=body("chassis"),
        wheel_bodies=np.array([body(f"wheel_{w}") for w in WHEELS]),
        knuckle_bodies=np.array([body(f"knuckle_{w}") for w in WHEELS]),
        susp_qpos=model.jnt_qposadr[susp].copy(),
        susp_dof=model.jnt_dofadr[susp].copy(),
        spin_qpos=model.jnt_qposadr[spin].copy(),
        spin_dof=model.jnt_dofadr[spin].copy(),
        steer_eq=np.array(steer_eq),
        steer_qpos=np.array([model.jnt_qposadr[j] if j >= 0 else -1 for j in steer]),
        clock_adr=int(model.sensor_adr[clock]),
        cg_accel_adr=int(model.sensor_adr[cg_acc]),
        accel_adr=int(model.sensor_adr[acc]),
        gyro_adr=int(model.sensor_adr[gyro]),
    )
