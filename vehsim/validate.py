"""The validation suite (issue 4): the plant against independent references, with a report.

    from vehsim.validate import run_suite, main
    results = run_suite(quick=True)          # list[CheckResult]
    main(Path("runs/validate"), quick=False)  # writes report.md + PNGs, returns 0 if all pass

Checks (each states its reference and tolerance in its CheckResult):

1. 14-DOF (stiff suspension, tyres without camber) vs the 7-DOF planar model of seed 000
   (vehsim.reference.planar7) on seed 000's manoeuvres: yaw rate, ay, sideslip, speed within
   5 % normalised RMS (RMS of the difference / peak |reference|); the nominal suspension is
   reported, not judged.
2. Quarter car: ``quarter_car_ref`` over a sinusoidal road, the front-left corner's sprung
   point vs seed 002's quarter car (vehsim.reference.quarter_car): body resonance
   1.05 +/- 0.05 Hz, wheel hop (|zu/z0| peak) 11.2 +/- 0.6 Hz, |zs/z0| within 5 % up to 15 Hz.
3. 0-60 mph of the Tesla Roadster and the Nissan Leaf (seed 002 section 3.2.3), built from published
   data, within 5 % of the published range; the plant within 3 % of an independent 1-D launch
   model on the same inputs. Seed 002's own inputs are reported (see ACCEL_NOTES).
4. Linear range at 80 km/h: fitted yaw-rate natural frequency and damping within 10 % of the
   bicycle model, steady yaw gain within 5 %.
5. Coast-down from 100 km/h: deceleration within 2 % of drag + rolling resistance over the
   effective mass.
6. Energy balance of a coasting, steered run within 1 %.

Manoeuvres are defined once, by the scenario files (:func:`manoeuvre`: the recorded driver
outputs of a scenario run), and given both to the plant (through
the :class:`ManoeuvreDriver` plug-in at 1 kHz with the pass-through controller at 1 kHz) and to
the 7-DOF model.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from vehsim.plugins import DriverDemand, PluginContext, SensorFrame


# ---------------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------------
@dataclass
class Row:
    """One compared figure: quantity, vehsim value, reference value, error, tolerance, pass."""

    quantity: str
    measured: float
    reference: float | str
    error: float | None
    tolerance: str
    passed: bool | None   # None: reported, not judged


@dataclass
class CheckResult:
    name: str
    reference: str
    tolerance: str
    passed: bool
    measured: dict[str, float] = field(default_factory=dict)
    rows: list[Row] = field(default_factory=list)
    plots: list[Path] = field(default_factory=list)
    notes: str = ""
    runtime: float = 0.0


def nrms(measured: np.ndarray, reference: np.ndarray) -> float:
    """RMS of the difference over the peak magnitude of the reference."""
    peak = float(np.max(np.abs(reference)))
    return float(np.sqrt(np.mean((measured - reference) ** 2)) / peak) if peak > 0 else math.inf


# ---------------------------------------------------------------------------------------------
# Manoeuvres: the scenario files are the one definition
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Manoeuvre:
    """Open-loop inputs of a manoeuvre, given both to the plant (``ManoeuvreDriver``) and to the
    reference models: time functions of the steering-wheel angle [deg], total wheel torque
    [N m] and brake pressure [bar]."""
    name: str
    description: str
    road: object
    mu: float
    speed_kph: float
    duration: float
    steer: Callable[[float], float] = lambda t: 0.0      # steering-wheel angle [deg]
    torque: Callable[[float], float] = lambda t: 0.0     # total wheel torque [N m]
    brake: Callable[[float], float] = lambda t: 0.0      # brake pressure [bar]
    window: tuple[float, float] | None = None            # compared time window [s]
    lateral: bool = True                                  # compare yaw rate, ay, beta
    vehicle: str = "seed000_ev"                           # models/vehicles/<name>.toml


# seed 000's manoeuvres (issue 4 check 1), as scenarios/<name>.toml defines them
CHECK1_SCENARIOS = ("step_steer_108_mu0p5", "dlc_72_mu0p8", "dlc_72_mu0p5", "accel_brake_high_mu",
                    "accel_brake_low_mu")


@functools.lru_cache(maxsize=None)
def manoeuvre(name: str) -> Manoeuvre:
    """The manoeuvre of ``scenarios/<name>.toml`` as open-loop inputs: the scenario runs once as
    a user runs it (its own driver, e.g. the path follower on the ISO 3888-1 course or a PI
    speed hold, on the nominal car), and its recorded driver outputs (steering-wheel angle,
    torque demand, brake pressure; 1 kHz, linearly interpolated) are what both models receive.
    Lateral signals are compared unless the scenario never steers."""
    import vehsim
    from vehsim.paths import resolve_scenario
    from vehsim.tyre.models import TyreChoice

    sc = vehsim.load_scenario(resolve_scenario(name), **{"output.rrd": False, "output.parquet": False})
    if sc.file.vehicle_set or sc.file.tyre != TyreChoice():
        # the replay runs the vehicle file as it is (and the 7-DOF is built from it)
        raise ValueError(f"{sc.source}: check 1 replays on the scenario's vehicle file without "
                         "vehicle_set or [tyre] overrides")
    res = vehsim.run(sc)
    if not res.ok:
        raise RuntimeError(f"scenario {name} failed: {res.failure}")
    t = res["t"]

    def trace(channel, scale=1.0):
        y = np.nan_to_num(res.channels.get(channel, np.zeros_like(t))) * scale
        return lambda tt: float(np.interp(tt, t, y))

    steer = trace("driver.steering_wheel_angle", 180.0 / math.pi)
    lateral = bool(np.any(np.abs(res["driver.steering_wheel_angle"]) > 1e-9))
    return Manoeuvre(name, sc.file.description, sc.file.road, float(sc.road.mu(res["x"][0], res["y"][0])),
                     sc.file.initial.speed_kph, sc.file.duration, steer, trace("driver.torque"),
                     trace("driver.brake_pressure"), lateral=lateral, vehicle=sc.file.vehicle)


class ManoeuvreDriver:
    """Plant-side test driver playing the open-loop inputs of :func:`manoeuvre` ``name``."""

    def __init__(self, name: str, rate_hz: float = 1000.0):
        self.m = manoeuvre(name)
        self.rate_hz = float(rate_hz)

    def reset(self, ctx: PluginContext) -> None:
        pass

    def update(self, t: float, sensors: SensorFrame) -> DriverDemand:
        m = self.m
        return DriverDemand(steering_wheel_angle=math.radians(m.steer(t)), torque=m.torque(t),
                            brake_pressure=max(m.brake(t), 0.0))


class AccelerationDriver:
    """Seed 002's launch: torque ramp to ``torque`` [N m] over ``ramp_time`` [s], optionally
    limited to the wheel power P = power_slope * Vw + power_offset [W] (Vw = mean driven wheel
    speed x rolling radius [m/s]). No traction control: the driven wheels' slip stays below
    0.07 once the car moves (the slip above 1 in the first 0.1 s is the slip ratio's
    definition at a few mm/s, kappa = (omega Re - Vx) / max(|Vx|, VXLOW/10), not wheel spin)."""

    def __init__(self, torque: float, ramp_time: float = 1.0, power_slope: float = 0.0,
                 power_offset: float = math.inf, rate_hz: float = 1000.0):
        self.torque, self.ramp = float(torque), float(ramp_time)
        self.slope, self.offset = float(power_slope), float(power_offset)
        self.rate_hz = float(rate_hz)

    def reset(self, ctx: PluginContext) -> None:
        self.radius = ctx.vehicle.wheel.rolling_radius
        self.mask = ctx.vehicle.motor.wheel_mask.astype(bool)

    def update(self, t: float, sensors: SensorFrame) -> DriverDemand:
        tq = self.torque * min(t / self.ramp, 1.0)
        w = float(np.mean(sensors.wheel_speed[self.mask]))
        if math.isfinite(self.offset) and w > 0.0:
            p = self.slope * w * self.radius + self.offset
            tq = min(tq, p / w)
        return DriverDemand(torque=tq)


# ---------------------------------------------------------------------------------------------
# Running the plant
# ---------------------------------------------------------------------------------------------
def plant_run(vehicle: str, road, speed_kph: float, duration: float, driver: str, options: dict,
              stiff: bool = False, camber: bool = True, vehicle_set: dict | None = None):
    import vehsim

    data = {"name": f"validate_{driver.rsplit(':', 1)[-1]}", "vehicle": vehicle, "road": road,
            "duration": duration, "seed": 1, "initial": {"speed_kph": speed_kph},
            "driver": {"name": driver, "options": options},
            "controller": {"name": "passthrough", "options": {"rate_hz": 1000.0}},
            "sensors": {"preset": "ideal"},
            "plant": {"stiff_suspension": stiff, "tyre_camber": camber},
            "output": {"rrd": False, "parquet": False}}
    if vehicle_set:
        data["vehicle_set"] = vehicle_set
    sc = vehsim.scenario_from_dict(data, None)
    res = vehsim.run(sc)
    if not res.ok:
        raise RuntimeError(f"plant run failed: {res.failure}")
    return sc, res


def run_manoeuvre(name: str, stiff: bool, camber: bool = False):
    m = manoeuvre(name)
    return plant_run(m.vehicle, m.road, m.speed_kph, m.duration, "vehsim.validate:ManoeuvreDriver",
                     {"name": name}, stiff=stiff, camber=camber)


def roll_stiffness_share(vehicle, tyre, stiff: bool) -> float:
    """Front share of the total roll stiffness (springs and bars in series with the tyres at
    their static loads): the quasi-static lateral load-transfer split of the plant's car."""
    from vehsim.linear import roll_stiffness

    front, rear = roll_stiffness(vehicle, tyre, suspension_scale=1000.0 if stiff else 1.0)
    return front / (front + rear)


# ---------------------------------------------------------------------------------------------
# Plot helper
# ---------------------------------------------------------------------------------------------
def _plot(path: Path, title: str, t, panels: list[tuple[str, list[tuple[str, np.ndarray, np.ndarray, str]]]]):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(panels)
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.2 * n + 0.6), sharex=True, squeeze=False)
    for ax, (ylabel, curves) in zip(axes[:, 0], panels):
        for label, x, y, style in curves:
            ax.plot(x, y, style, label=label, lw=1.4)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------
# Check 1: 14-DOF vs 7-DOF
# ---------------------------------------------------------------------------------------------
SIGNALS_LAT = (("yaw_rate", "yaw rate [rad/s]", 1.0), ("ay", "ay [m/s^2]", 1.0),
               ("beta", "sideslip [deg]", 180 / math.pi), ("speed", "speed [m/s]", 1.0))
SIGNALS_LONG = (("speed", "speed [m/s]", 1.0), ("ax", "ax [m/s^2]", 1.0))


MIN_COMPARED_SPEED = 2.0  # m/s: below it the models are not compared (slip singular at rest)


def compare_planar7(name: str, stiff: bool = True, share: str = "matched", plant=None):
    """Plant vs 7-DOF for one manoeuvre: {signal: NRMS}, plant result (compared span, ground-
    plane beta), reference channels. ``plant``: a (scenario, result) of
    ``run_manoeuvre(name, stiff)`` to compare again (it is not modified)."""
    import copy

    from vehsim.reference.planar7 import Planar7, Planar7Inputs

    m = manoeuvre(name)
    sc, res = run_manoeuvre(name, stiff) if plant is None else plant
    veh, tyre = sc.vehicle, sc.tyre
    from vehsim.linear import roll_stiffness
    # The car's roll on its tyres (and springs) for the 7-DOF's roll gain; its front share
    # splits the lateral transfer ("matched"), or eq 5's lr / l does ("eq5").
    kw = {"roll_stiffness": sum(roll_stiffness(veh, tyre, suspension_scale=1000.0 if stiff else 1.0))}
    if share == "matched":
        kw["lateral_share_front"] = roll_stiffness_share(veh, tyre, stiff)
    ref_model = Planar7.from_vehicle(veh, tyre, mu=m.mu, **kw)
    # A standing start: the slip of both models is singular at rest, so the 7-DOF starts
    # rolling freely at the plant's speed when the plant first reaches MIN_COMPARED_SPEED.
    k0 = 0 if m.speed_kph / 3.6 >= MIN_COMPARED_SPEED else int(np.argmax(res["speed"] >= MIN_COMPARED_SPEED))
    t0 = float(res["t"][k0])
    t = res["t"][k0:] - t0
    res = copy.copy(res)
    res.channels = {k: v[k0:] for k, v in res.channels.items()}
    res.channels["t"] = t
    grid = np.arange(0.0, m.duration - t0 + 0.0005, 0.001)
    shifted = [lambda x, f=f: f(x + t0) for f in (m.steer, m.torque, m.brake)]
    inputs = Planar7Inputs.from_functions(grid, *shifted, ref_model.params)
    # The plant's ECU acts one physics step later: shift the inputs by one step (1 ms).
    inputs = Planar7Inputs(inputs.t + sc.file.plant.dt, inputs.steer, inputs.torque, inputs.brake)
    ref = ref_model.simulate(inputs, float(res["speed"][0]), t)
    sel = np.ones_like(t, dtype=bool)
    if not m.lateral:  # stop comparing before the car stops (wheel locking at standstill)
        sel = (ref["speed"] > MIN_COMPARED_SPEED) | (t < 1.0)
        sel &= np.cumsum(~sel) == 0
    # Sideslip of the ground-plane motion: the roll rate p moves the CG (h above the ground,
    # where a car rolling on its tyres turns) sideways by -p h, a motion the planar model has
    # no degree of freedom for; the raw CG sideslip is reported as beta_cg.
    res.channels["beta_cg"] = res["beta"].copy()
    res.channels["beta"] = np.arctan2(res["vy"] + res["roll_rate"] * veh.mass.cg_height, res["vx"])
    ref["beta_cg"] = ref["beta"]
    sigs = SIGNALS_LAT if m.lateral else SIGNALS_LONG
    err = {s: nrms(res[s][sel], ref[s][sel]) for s, _, _ in sigs}
    if m.lateral:
        err["beta_cg"] = nrms(res["beta_cg"][sel], ref["beta"][sel])
    return err, sc, res, ref, sel


def check_planar7(out_dir: Path | None, quick: bool) -> CheckResult:
    t0 = time.perf_counter()
    names = list(CHECK1_SCENARIOS) if not quick else ["step_steer_108_mu0p5", "dlc_72_mu0p5", "accel_brake_high_mu"]
    rows, plots, ok = [], [], True
    measured = {}
    for name in names:
        stiff_run = run_manoeuvre(name, stiff=True)
        err, sc, res, ref, sel = compare_planar7(name, stiff=True, plant=stiff_run)
        m = manoeuvre(name)
        err_eq5 = compare_planar7(name, stiff=True, share="eq5", plant=stiff_run)[0]
        for s, v in err_eq5.items():
            rows.append(Row(f"{name}: {s} NRMS (stiff, 7-DOF with eq 5's lr/l lateral split)", v, "7-DOF", v, "reported", None))
        for s, v in err.items():
            passed = v <= 0.05 if s != "beta_cg" else None
            ok &= passed is not False
            rows.append(Row(f"{name}: {s} NRMS (stiff)", v, "7-DOF", v, "NRMS <= 0.05" if passed is not None else "reported", passed))
            measured[f"{name}.{s}.stiff"] = v
        err_n, _, res_n, _, _ = compare_planar7(name, stiff=False)
        for s, v in err_n.items():
            rows.append(Row(f"{name}: {s} NRMS (nominal suspension)", v, "7-DOF", v, "reported", None))
            measured[f"{name}.{s}.nominal"] = v
        if out_dir is not None:
            t = res["t"]
            sigs = SIGNALS_LAT if m.lateral else SIGNALS_LONG
            panels = [(lab, [("vehsim 14-DOF stiff", t[sel], res[s][sel] * k, "b-"),
                             ("vehsim 14-DOF nominal", t[sel], res_n[s][sel] * k, "g:"),
                             ("7-DOF reference", t[sel], ref[s][sel] * k, "r--")]) for s, lab, k in sigs]
            plots.append(_plot(out_dir / f"planar7_{name}.png", f"14-DOF vs 7-DOF: {m.description}", t, panels))
    return CheckResult("1. 14-DOF vs 7-DOF planar model (seed 000)",
                       "vehsim.reference.planar7: seed 000 eqs 1-5, 9 with the same MF tyres, solve_ivp (LSODA)",
                       "NRMS (RMS difference / peak |reference|) <= 5 % with stiff suspension; nominal reported",
                       ok, measured, rows, plots, runtime=time.perf_counter() - t0,
                       notes="The 7-DOF model's quasi-static wheel loads are seed 000 eq 5 completed with what else acts "
                             "on the car (vehsim.reference.planar7): the drag on its own line (at the CG, not at the ground: "
                             "eq 5's m ax h alone moves D h / l, 57 N at 100 km/h, onto the front axle), the tyres' Mx and My, "
                             "the wheels' spin angular momentum (gyroscopic roll moment r Iw sum omega, 55 N m in the step "
                             "steer, and Iw sum omega' in pitch) and the roll of the car on its tyres (gravity's moment "
                             "m g h phi, roll gain 1 / (1 - m g h / K)); the lateral transfer is split front:rear by the "
                             "plant car's roll-stiffness distribution (springs and bars in series with the tyres: 0.51 "
                             "front stiff, 0.63 nominal) instead of eq 5's lr/l = 0.65, which is reported alongside. In the "
                             "step steer's steady state the 7-DOF's loads are then within 1 N of the plant's (55 N without these "
                             "completions); what remains is the car's roll and pitch inertia on its tyres (transients, a degree "
                             "of freedom the planar model lacks). Sideslip is that of "
                             "the ground-plane motion (CG lateral velocity + roll rate x h); the raw CG value is beta_cg. "
                             "Manoeuvres: scenarios/<name>.toml, run once as a user runs them (their own driver on the nominal car); "
                             "the recorded steering, torque and brake demands are then the open-loop inputs of both models. "
                             "A standing start is compared from 2 m/s on (time axis from there; the reference starts free "
                             "rolling, its slip builds in about 30 ms). "
                             "Manoeuvres: "
                             + "; ".join(f"{n}: {manoeuvre(n).description}" for n in names) + ".")


# ---------------------------------------------------------------------------------------------
# Check 2: quarter car
# ---------------------------------------------------------------------------------------------
QC_AMPLITUDE = 0.005  # m, road sine amplitude (5 mm: linear range, far from the stops)
# m/s, constant forward speed; road frequency f = QC_SPEED / wavelength. High, because the
# road normal tilts with the bump slope (2 pi a f / v): the tyre force along it has a
# longitudinal part at the ground that pitches the body, a coupling of the real 14-DOF car
# the quarter car lacks (front/rear corners differ by about +/-5 % at the body resonance at
# 15 m/s, +/-3 % at 30 m/s, halving again at 60 m/s).
QC_SPEED = 60.0


def quarter_car_point(f_hz: float, quick: bool = False, speed: float | None = None) -> dict:
    """Drive quarter_car_ref straight at QC_SPEED over sine bumps of wavelength QC_SPEED / f
    on both sides and measure, at each corner, the sprung-mass displacement above the wheel
    (the body point at the wheel's x, y) and the wheel centre, against the road under that
    wheel. With the vehicle's dynamic-index-1 roll and pitch inertias the corners are
    decoupled, so each corner is seed 002's quarter car whatever the road does under the
    other wheels (the rear wheels see the road wheelbase / QC_SPEED later). Returns
    |zs/z0|, |zu/z0| of the front-left corner (``zs``, ``zu``) and of every corner
    (``zs_all``)."""
    from vehsim.vehicle import load_vehicle

    veh = load_vehicle("quarter_car_ref")
    v = QC_SPEED if speed is None else float(speed)
    lam = v / f_hz
    settle = 4.0 if not quick else 3.0
    periods = max(4, int(math.ceil(2.0 * f_hz)))
    duration = 0.5 + settle + periods / f_hz
    x_start = veh.mass.cg_to_front_axle + v * 0.5   # the front wheels reach the bumps at 0.5 s
    road = {"name": "qc_sine", "friction": {"base": 1.0},
            "height": {"kind": "sine_bumps", "amplitude": QC_AMPLITUDE, "wavelength": lam,
                       "x_start": x_start, "x_end": x_start + lam * math.ceil((v * duration + 10) / lam),
                       "side": "both"}}
    # Free coasting: the test tyre has no rolling resistance and quarter_car_ref no drag, so
    # the car keeps its speed with no drive torque (a speed hold would put its torque
    # fluctuations, Fx at the ground, into the body's pitch).
    drv = {"rate_hz": 1000.0}
    sc, res = plant_run("quarter_car_ref", road, v * 3.6, duration, "open_loop", drv)
    t, x = res["t"], res["x"]
    W = ("fl", "fr", "rl", "rr")
    mu = veh.unsprung_masses
    q = np.column_stack([res[f"susp_travel_{w}"] for w in W])
    # Sprung-mass CG heave: the total CG less the unsprung masses' travel relative to the
    # body (the corners are symmetric about the CG, so pitch and roll drop out of the sum).
    zs_cg = res["z"] - (q * mu).sum(axis=1) / veh.mass.total
    # Body point above each wheel: R[2, :] . (x_i, y_i, 0) with R[2, 0] = -sin(pitch),
    # R[2, 1] = cos(pitch) sin(roll) (pitch + nose down, roll + right side down).
    xy = veh.wheel_xy
    r20 = -np.sin(res["pitch"])
    r21 = np.cos(res["pitch"]) * np.sin(res["roll"])
    zs = zs_cg[:, None] + r20[:, None] * xy[None, :, 0] + r21[:, None] * xy[None, :, 1]
    zu = zs + q
    sel = t >= duration - periods / f_hz
    # the frequency the car actually saw: measured mean speed / wavelength
    v_run = float(np.mean(res["vx"][sel]))
    out = {"f": v_run / lam, "f_nominal": f_hz, "speed": v_run, "wavelength": lam, "zs_all": [], "zu_all": []}
    for i in range(4):
        # road phase under wheel i (its x = x_cg + x_i on a straight run)
        theta = 2 * math.pi * (x[sel] + xy[i, 0] - x_start) / lam
        basis = np.column_stack([np.cos(theta), np.sin(theta), np.ones_like(theta), t[sel] - t[sel].mean()])
        for key, sig in (("zs_all", zs[sel, i]), ("zu_all", zu[sel, i])):
            c, *_ = np.linalg.lstsq(basis, sig, rcond=None)
            out[key].append(math.hypot(c[0], c[1]) / QC_AMPLITUDE)
    out["zs"], out["zu"] = out["zs_all"][0], out["zu_all"][0]
    return out


def _peak_fit(f, a, lo, hi):
    """Frequency of the maximum of a sampled curve inside [lo, hi] (parabola through the
    highest sample and its neighbours in log-frequency)."""
    f, a = np.asarray(f), np.asarray(a)
    idx = np.where((f >= lo) & (f <= hi))[0]
    k = idx[np.argmax(a[idx])]
    if k == 0 or k == len(f) - 1:
        return float(f[k])
    x = np.log(f[k - 1:k + 2])
    c = np.polyfit(x, a[k - 1:k + 2], 2)
    return float(np.exp(-c[1] / (2 * c[0]))) if c[0] < 0 else float(f[k])


def check_quarter_car(out_dir: Path | None, quick: bool) -> CheckResult:
    from vehsim.reference.quarter_car import QuarterCar

    t0 = time.perf_counter()
    qc = QuarterCar.seed002()
    if quick:
        freqs = [0.5, 0.9, 1.0, 1.05, 1.1, 1.2, 2.0, 5.0, 9.0, 10.0, 10.5, 11.0, 11.5, 12.0, 15.0]
    else:
        freqs = sorted(set([0.5, 0.7, 0.8, 0.9, 0.95, 1.0, 1.025, 1.05, 1.075, 1.1, 1.15, 1.2, 1.3, 1.5,
                            2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 9.5, 10.0, 10.25, 10.5, 10.75, 11.0,
                            11.25, 11.5, 12.0, 12.5, 13.0, 14.0, 15.0, 17.0, 20.0]))
    pts = [quarter_car_point(f, quick) for f in freqs]
    f = np.array([p["f"] for p in pts])  # measured: mean speed / wavelength
    zs = np.array([p["zs"] for p in pts])
    zu = np.array([p["zu"] for p in pts])
    ref = np.abs(qc.sprung_response(f))
    ratio = zs / ref - 1.0
    upto = f <= 15.0
    worst = float(np.max(np.abs(ratio[upto])))
    body = _peak_fit(f, zs, 0.5, 2.0)
    hop = _peak_fit(f, zs, 9.0, 13.0)
    hop_u = _peak_fit(f, zu, 9.0, 13.0)
    rows = [Row("body resonance [Hz] (peak of |zs/z0|)", body, 1.05, body - 1.05, "1.05 +/- 0.05 Hz", abs(body - 1.05) <= 0.05),
            Row("wheel-hop resonance [Hz] (peak of |zu/z0|, seed eq 3.18's tyre resonance)", hop_u, 11.2, hop_u - 11.2,
                "11.2 +/- 0.6 Hz", abs(hop_u - 11.2) <= 0.6),
            Row("wheel-hop bump of |zs/z0| [Hz] (vehsim / reference model)", hop, f"{qc.peak(9.0, 13.0):.3f}",
                hop - qc.peak(9.0, 13.0), "reported (the model's own bump is below 10.6 Hz)", None),
            Row("max | |zs/z0| / reference - 1 |, f <= 15 Hz", worst, 0.0, worst, "<= 0.05", worst <= 0.05),
            Row("reference: body peak, wheel-hop bump of |zs/z0| [Hz]", qc.peak(0.5, 2.0), f"{qc.peak(9.0, 13.0):.3f}", None, "-", None),
            Row("wheel hop of |zu/z0| [Hz] (vehsim / reference model)", hop_u, f"{qc.peak(9.0, 13.0, unsprung=True):.3f}", None, "reported", None),
            Row("seed 002 figures: f_d (eqs 3.14-3.17), sqrt(Ku/Mu)/2pi (eq 3.18) [Hz]", qc.body_damped_frequency,
                f"{qc.tyre_frequency:.3f}", None, "-", None)]
    plots = []
    if out_dir is not None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        ff = np.logspace(np.log10(0.3), np.log10(25), 600)
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
        a1.loglog(ff, np.abs(qc.sprung_response(ff)), "r-", label="quarter car (seed 002 eqs 3.10-3.11)")
        a1.loglog(f, zs, "bo", ms=4, label="vehsim quarter_car_ref, front-left corner")
        a1.loglog(ff, np.abs(qc.unsprung_response(ff)), "m--", lw=1, label="reference |zu/z0|")
        a1.loglog(f, zu, "gs", ms=3, label="vehsim |zu/z0|")
        a1.axvline(1.05, color="k", lw=0.5, ls=":")
        a1.axvline(11.2, color="k", lw=0.5, ls=":")
        a1.set_ylabel("|z / z0|")
        a1.grid(True, which="both", alpha=0.3)
        a1.legend(fontsize=8)
        a2.semilogx(f, 100 * ratio, "bo-", ms=4)
        a2.axhspan(-5, 5, color="g", alpha=0.1)
        a2.axvline(15, color="k", lw=0.5, ls=":")
        a2.set_ylabel("|zs/z0| error [%]")
        a2.set_xlabel("road frequency [Hz]")
        a2.grid(True, which="both", alpha=0.3)
        fig.suptitle("Sprung-mass response to road displacement: vehsim vs seed 002 quarter car", fontsize=10)
        fig.tight_layout()
        p = out_dir / "quarter_car.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        plots.append(p)
    ok = all(r.passed for r in rows if r.passed is not None)
    return CheckResult("2. Quarter car frequency response (seed 002 section 3.2.2)",
                       "vehsim.reference.quarter_car: seed 002 eqs 3.10-3.11, table 3.3 (analytic)",
                       "body 1.05 +/- 0.05 Hz, wheel hop 11.2 +/- 0.6 Hz, magnitude within 5 % to 15 Hz",
                       ok, {"body_hz": body, "hop_hz": hop, "max_mag_error": worst}, rows, plots,
                       notes=f"{len(freqs)} frequencies, road amplitude {QC_AMPLITUDE * 1000:g} mm, coasting at "
                             f"{QC_SPEED:g} m/s, wavelength = speed / f, both sides; front-left corner: sprung-mass point "
                             "above the wheel vs the road under it (frequency from the measured mean speed). The corners "
                             "decouple through the dynamic-index-1 roll and pitch inertias of quarter_car_ref; its tyre is "
                             "a linear undamped spring with a constant rolling radius and no rolling resistance, as in the "
                             "seed. The wheel-hop resonance is judged on |zu/z0| (seed eq 3.18, sqrt(Ku/Mu)/2 pi): the "
                             "seed model's own bump of |zs/z0| lies at 10.63 Hz, just outside 11.2 +/- 0.6 Hz.",
                       runtime=time.perf_counter() - t0)


# ---------------------------------------------------------------------------------------------
# Check 3: 0-60 mph
# ---------------------------------------------------------------------------------------------
MPH = 0.44704  # m/s


@dataclass(frozen=True)
class PublishedLaunch:
    """A published acceleration test: split times [s] to speeds [mph], with its source."""

    source: str
    splits: dict[float, float]


@dataclass(frozen=True)
class LaunchCase:
    """One car's 0-60 mph check: the driver's torque ramp (seed 002's, ``ramp_time`` [s]) to the
    motor's peak torque at the wheels, published tests, and the seed's own inputs for the report.

    ``identify_from``: (test index, speed [mph]) whose published time identifies the wheel power
    [W] (the constant-power limit of the motors, summed over the driven wheels); None: the
    vehicle file's published motor envelope is used as it is."""

    vehicle: str
    tests: tuple[PublishedLaunch, ...]
    seed_options: dict
    seed_label: str
    identify_from: tuple[int, float] | None = None
    ramp_time: float = 1.0
    variants: tuple = ()   # (label, vehicle_set, driver options, reference 0-60 [s]): reported


LAUNCH_CASES = (
    LaunchCase("tesla_roadster",
               (PublishedLaunch("Tesla Motors 2011 (Roadster 2.5)", {60.0: 3.9}),
                PublishedLaunch("Car and Driver, Robinson 2009", {60.0: 3.7})),
               {"torque": 2750.0}, "seed 002 table 3.4 sim 4: ramp to 2750 N m",
               variants=(("with a 75 kg driver (curb mass 1235 + 75 kg)",
                          {"mass": {"total": 1310.0, "sprung": 1150.0}}, {}, 3.9),
                         ("Roadster 2.5 Sport envelope (400 N m x 8.27 = 3308 N m, 215 kW) vs its 3.7 s",
                          {"motor": {"max_torque": 1654.0}}, {"torque": 3308.0}, 3.7))),
    LaunchCase("nissan_leaf",
               (PublishedLaunch("Car and Driver, December 2010", {60.0: 10.0, 80.0: 18.7}),
                PublishedLaunch("Edmunds, April 2011", {30.0: 3.4, 45.0: 6.1, 60.0: 10.2, 75.0: 16.4}),
                PublishedLaunch("Consumer Reports, November 2011", {60.0: 10.3})),
               {"torque": 2220.0, "power_slope": 1700.0, "power_offset": 31000.0},
               "seed 002 table 3.5 sim 3: ramp to 2220 N m, P = 1.7 Vw + 31 kW",
               identify_from=(0, 80.0)),
)
ACCEL_BAND = (60.0, 0.05)  # the check: 0-60 mph within 5 % of the range of the first two tests


def launch_run(vehicle: str, options: dict, duration: float, wheel_power: float | None = None,
               vehicle_set: dict | None = None):
    """Plant run of a launch from rest on dry asphalt; ``wheel_power`` [W, all driven wheels]
    replaces the vehicle file's motor power, ``vehicle_set`` other vehicle fields. Returns
    (scenario, result)."""
    from vehsim.vehicle import load_vehicle

    n = int(load_vehicle(vehicle).motor.wheel_mask.sum())
    vset = dict(vehicle_set or {})
    if wheel_power is not None:
        vset["motor"] = dict(vset.get("motor", {}), max_power=wheel_power / n)
    return plant_run(vehicle, "dry_asphalt", 0.0, duration, "vehsim.validate:AccelerationDriver",
                     dict(options, rate_hz=1000.0), vehicle_set=vset or None)


def split_time(t: np.ndarray, speed: np.ndarray, target: float) -> float:
    """First time [s] ``speed`` reaches ``target`` [m/s], interpolated; inf if never."""
    from vehsim.metrics import first_crossing

    tc = first_crossing(t, speed, target)
    return tc if math.isfinite(tc) else math.inf


def launch_reference(vehicle: str, options: dict, wheel_power: float | None = None,
                     target: float = 60.0 * MPH, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Independent 1-D launch model: seed 002 eqs 3.12-3.13 (m v' = Fx - Da - Rr, J w' = T - r Fx)
    in the rigid-wheel limit (no slip, no pitch motion), integrated by solve_ivp to ``target`` [m/s].

    (m + sum J / (Re Rl)) v' = T / Rl - 0.5 rho CdA v^2 - QSY1 (R0 / Rl) m g, with T the driver's
    ramp, capped by the motor envelope (peak torque; power / w per driven wheel, w = v / Re) and
    the driver's power limit. Rl is the driven wheels' loaded radius from the tyre's vertical law
    at the load of eq 5 with quasi-static pitch transfer (m a h / l), Re the effective rolling
    radius, both from the tyre model (vehsim.tyre, the one piece shared with the plant).
    Returns (t [s], v [m/s])."""
    from scipy.integrate import solve_ivp

    from vehsim.scenario import resolve_tyre
    from vehsim.tyre.magic_formula import (
        MagicFormulaTyre,
        effective_rolling_radius,
        static_deflection,
    )
    from vehsim.vehicle import GRAVITY, load_vehicle

    veh = load_vehicle(vehicle)
    tyre = MagicFormulaTyre.from_tir(resolve_tyre(veh.wheel.tyre, None))
    m, h, l = veh.mass.total, veh.mass.cg_height, veh.wheelbase
    driven = veh.motor.wheel_mask.astype(bool)
    n = int(driven.sum())
    rear = bool(driven[2])
    static = float(veh.static_wheel_loads[driven][0])
    t_max = n * veh.motor.max_torque
    p_motor = (veh.motor.max_power * n) if wheel_power is None else wheel_power
    ramp, torque = float(options.get("ramp_time", 1.0)), float(options["torque"])
    slope, offset = float(options.get("power_slope", 0.0)), float(options.get("power_offset", math.inf))
    r0, krr = tyre.param("UNLOADED_RADIUS"), tyre.param("QSY1")
    k_drag = 0.5 * veh.aero.air_density * veh.aero.drag_area
    inertia = 4 * veh.wheel.spin_inertia

    def radii(a):
        fz = static + (1 if rear else -1) * m * a * h / (l * n)
        return r0 - static_deflection(tyre, fz), effective_rolling_radius(tyre.p, fz, 10.0, 0.0)

    def accel(t, v):
        a = 0.0
        for _ in range(3):  # Rl depends weakly on a through the load transfer: fixed point
            rl, re = radii(a)
            tq = min(torque * min(t / ramp, 1.0), t_max)
            if v > 0.0:
                w = v / re
                tq = min(tq, p_motor / w, (slope * v + offset) / w)
            a = (tq / rl - k_drag * v * v - krr * (r0 / rl) * m * GRAVITY) / (m + inertia / (re * rl))
        return a

    def rhs(t, y):
        return [accel(t, max(y[0], 0.0))]

    reach = lambda t, y: y[0] - target  # noqa: E731
    reach.terminal = True
    sol = solve_ivp(rhs, (0.0, 120.0), [0.0], max_step=dt, events=reach, rtol=1e-8, atol=1e-9)
    return sol.t, sol.y[0]


def ramp_to_peak(case: LaunchCase) -> dict:
    """The driver options of ``case``: seed 002's ramp to the motors' peak torque at the wheels."""
    from vehsim.vehicle import load_vehicle

    motor = load_vehicle(case.vehicle).motor
    return {"torque": motor.max_torque * float(motor.wheel_mask.sum()), "ramp_time": case.ramp_time}


def launch_duration(case: LaunchCase) -> float:
    """Run length [s] of ``case``'s launches: 1.3 x its slowest published split."""
    return max(max(p.splits.values()) for p in case.tests) * 1.3


def identify_wheel_power(case: LaunchCase, quick: bool):
    """The wheel power [W] with which the plant matches the published time of
    ``case.identify_from`` (brentq on the plant); returns (power, residual [s], the plant
    result at that power, ``launch_duration(case)`` long)."""
    from scipy.optimize import brentq

    test, mph = case.identify_from
    target = case.tests[test].splits[mph]
    opts = ramp_to_peak(case)
    last: dict = {}   # the latest evaluation only (a run is tens of MB)

    def residual(p):
        if last.get("power") != p:
            last.update(power=p, result=launch_run(case.vehicle, opts, launch_duration(case), wheel_power=p)[1])
        return split_time(last["result"]["t"], last["result"]["speed"], mph * MPH) - target

    p = brentq(residual, 30e3, 150e3, xtol=500.0 if quick else 50.0)
    resid = residual(p)   # a new run only if brentq's last evaluation was elsewhere
    return p, resid, last["result"]


def check_acceleration(out_dir: Path | None, quick: bool) -> CheckResult:
    from vehsim.vehicle import load_vehicle

    t0 = time.perf_counter()
    rows, measured, curves = [], {}, []
    band_mph, band_tol = ACCEL_BAND
    for case in LAUNCH_CASES:
        veh = load_vehicle(case.vehicle)
        n = int(veh.motor.wheel_mask.sum())
        opts = ramp_to_peak(case)
        power, res = None, None
        dur = launch_duration(case)
        if case.identify_from is not None:
            power, resid, res = identify_wheel_power(case, quick)
            src = case.tests[case.identify_from[0]]
            rows.append(Row(f"{case.vehicle} wheel power identified from {src.source} "
                            f"0-{case.identify_from[1]:g} mph = {src.splits[case.identify_from[1]]} s [kW]",
                            power / 1e3, f"rated {veh.motor.max_power * n / 1e3:g} kW", power / (veh.motor.max_power * n) - 1,
                            f"reported (time residual {resid:+.3f} s)", None))
        if res is None:
            _, res = launch_run(case.vehicle, opts, dur)
        t60 = split_time(res["t"], res["speed"], band_mph * MPH)
        published = [p.splits[band_mph] for p in case.tests[:2]]
        lo, hi = (1 - band_tol) * min(published), (1 + band_tol) * max(published)
        label = (f"published motor envelope, {opts['torque']:.0f} N m / {veh.motor.max_power * n / 1e3:g} kW at the wheels"
                 if power is None else f"{opts['torque']:.0f} N m, identified {power / 1e3:.1f} kW at the wheels")
        rows.append(Row(f"{case.vehicle} 0-60 mph [s] ({label}; ramp {case.ramp_time:g} s)", t60,
                        " / ".join(f"{p.splits[band_mph]}" for p in case.tests[:2]),
                        t60 / (sum(published) / 2) - 1, f"[{lo:.3f}, {hi:.3f}] s (5 % about the published range)",
                        lo <= t60 <= hi))
        measured[case.vehicle] = t60
        for p in case.tests:
            for mph, tp in sorted(p.splits.items()):
                if (mph == band_mph and p in case.tests[:2]) or (case.identify_from and p is case.tests[case.identify_from[0]]
                                                                 and mph == case.identify_from[1]):
                    continue
                ts = split_time(res["t"], res["speed"], mph * MPH)
                rows.append(Row(f"{case.vehicle} 0-{mph:g} mph [s] vs {p.source}", ts, tp, ts / tp - 1, "reported", None))
        tr, vr = launch_reference(case.vehicle, opts, power)
        t1d = float(tr[-1])
        rows.append(Row(f"{case.vehicle} 0-60 mph vs independent 1-D model (seed 002 eqs 3.12-3.13, rigid wheels, same inputs) [s]",
                        t60, t1d, t60 / t1d - 1, "3 %", abs(t60 / t1d - 1) <= 0.03))
        moving = res["vx"] > 1.0
        rows.append(Row(f"{case.vehicle} max slip of driven wheels once moving (vx > 1 m/s) [-]",
                        float(max(np.max(res[f"kappa_{w}"][moving]) for w in ("fl", "fr", "rl", "rr"))), "-", None,
                        "reported", None))
        for label, vset, drv, ref in case.variants:
            _, res_v = launch_run(case.vehicle, dict(opts, **drv), dur, vehicle_set=vset)
            tv = split_time(res_v["t"], res_v["speed"], band_mph * MPH)
            rows.append(Row(f"{case.vehicle} 0-60 mph, {label} [s]", tv, ref, tv / ref - 1, "reported (sensitivity)", None))
        if power is not None:
            _, res_r = launch_run(case.vehicle, opts, dur)
            tr60 = split_time(res_r["t"], res_r["speed"], band_mph * MPH)
            rows.append(Row(f"{case.vehicle} 0-60 mph with the rated envelope, {veh.motor.max_power * n / 1e3:g} kW "
                            "at the wheels (no driveline loss) [s]", tr60, " / ".join(f"{p}" for p in published),
                            tr60 / (sum(published) / 2) - 1, "reported (see notes)", None))
        # the seed's own inputs, as its tables give them, on the published car
        seed_opts = dict(case.seed_options, ramp_time=case.ramp_time)
        _, res_s = launch_run(case.vehicle, seed_opts, dur)
        ts60 = split_time(res_s["t"], res_s["speed"], band_mph * MPH)
        tr_s, _ = launch_reference(case.vehicle, seed_opts)
        rows.append(Row(f"{case.vehicle} 0-60 mph with {case.seed_label} [s] (1-D model: {tr_s[-1]:.2f} s)", ts60,
                        " / ".join(f"{p}" for p in published), ts60 / (sum(published) / 2) - 1,
                        "reported (see notes)", None))
        for p in case.tests:
            if 30.0 in p.splits:  # where the seed's inputs fall short: the start
                ts30 = split_time(res_s["t"], res_s["speed"], 30.0 * MPH)
                rows.append(Row(f"{case.vehicle} 0-30 mph with {case.seed_label} [s] vs {p.source}", ts30,
                                p.splits[30.0], ts30 / p.splits[30.0] - 1, "reported (see notes)", None))
        curves.append((case, res, res_s, tr, vr, t60, power))
    if out_dir is not None:
        plots = [_plot_launches(out_dir / "acceleration.png", curves)]
    else:
        plots = []
    names = " / ".join(" / ".join(f"{p.splits.get(60.0, '-')} s ({p.source})" for p in c.tests) for c in LAUNCH_CASES)
    return CheckResult("3. 0-60 mph acceleration runs (seed 002 section 3.2.3)",
                       f"published 0-60 mph: {names}",
                       "0-60 mph within 5 % of the range of the first two published times; plant within 3 % of the 1-D model",
                       all(r.passed for r in rows if r.passed is not None), measured, rows, plots,
                       notes=ACCEL_NOTES, runtime=time.perf_counter() - t0)


ACCEL_NOTES = (
    "Both cars are built from published data (models/vehicles/tesla_roadster.toml, nissan_leaf.toml, with "
    "sources): curb mass, wheelbase and weight split, tyre size, Cd A, and the motor envelope at the wheels "
    "(peak torque x reduction ratio, peak power). The driver ramps the torque demand to the motors' peak over "
    "1 s, seed 002's launch (table 3.4 sim 4). Roadster: the published envelope (370 N m x 8.27 = 3060 N m, "
    "215 kW) is used as it is. Leaf: the rated 80 kW is more than the 2011 Leaf delivers at its wheels in a "
    "test (lossless, 80 kW gives 0-60 mph about 8 % quick, as seed 002's sim 2 found it '15 %' quick), and no driveline "
    "efficiency is published, so the wheel power is identified from one published figure (Car and Driver's "
    "0-80 mph, 18.7 s) and the check predicts the 0-60 mph times of three tests and Edmunds' other splits. "
    "Seed 002's own inputs are reported, not judged: its 2750 N m and 2220 N m are wheel torques of a quarter "
    "vehicle with r = 0.25 m (table 3.3), about 11 kN and 8.9 kN of drive force, against 8.7 kN and 7.0 kN at "
    "the published radii; and its power line P = 1.7 Vw + 31 kW was fitted over 10-45 m/s and is too low below "
    "that (see its 0-30 mph row). On those inputs the plant and the "
    "independent 1-D model agree as closely as on the published ones, so the difference lies in the inputs. "
    "Test conditions: both cars carry their published curb mass and no driver (the Leaf's 1525 kg is seed "
    "002's figure and Edmunds' curb weight). Magazine tests carry a driver, and Car and Driver's times start "
    "after a 1-ft rollout (a few tenths of a second off a standing start); the two work in opposite "
    "directions and neither is modelled. The Roadster's sensitivity rows show the first: with a 75 kg driver "
    "it runs 0-60 mph in about 4.2 s, outside the band. The Leaf's identified wheel power absorbs the test's "
    "conditions, since it is identified from a test run."
)


def _plot_launches(path: Path, curves) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(curves), figsize=(12, 4.4), squeeze=False)
    for ax, (case, res, res_s, tr, vr, t60, power) in zip(axes[0], curves):
        ax.plot(res["t"], res["speed"] / MPH, "b-", lw=1.6, label="vehsim, published envelope" if power is None
                else f"vehsim, {power / 1e3:.1f} kW identified")
        ax.plot(tr, vr / MPH, "k--", lw=1.2, label="1-D model (seed 002 eqs 3.12-3.13), same inputs")
        ax.plot(res_s["t"], res_s["speed"] / MPH, "-", color="0.6", lw=1.2, label=case.seed_label)
        for p, mk in zip(case.tests, ("o", "s", "^")):
            ts, vs = zip(*sorted((t, v) for v, t in p.splits.items()))
            ax.plot(ts, vs, mk, ms=7, mfc="none", mew=1.6, label=p.source)
        ax.axhline(60.0, color="k", lw=0.6, ls=":")
        top = max(max(p.splits) for p in case.tests)
        ax.set_xlim(0, max(max(p.splits.values()) for p in case.tests) * 1.1)
        ax.set_ylim(0, top * 1.08)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("speed [mph]")
        ax.set_title(f"{case.vehicle}: 0-60 mph {t60:.2f} s")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------
# Check 4: linear range vs bicycle model
# ---------------------------------------------------------------------------------------------
def linear_step(kph: float = 80.0, target_ay: float = 1.0, stiff: bool = False):
    from vehsim.linear import bicycle_model
    from vehsim.reference.bicycle import YawTransfer, fit_yaw_transfer, yaw_transfer
    from vehsim.scenario import resolve_tyre
    from vehsim.tyre.magic_formula import MagicFormulaTyre
    from vehsim.vehicle import load_vehicle

    veh = load_vehicle("seed000_ev")
    tyre = MagicFormulaTyre.from_tir(resolve_tyre(veh.wheel.tyre, None))
    bike = bicycle_model(veh, tyre, aligning=True)
    vx = kph / 3.6
    delta = target_ay / vx**2 * (bike.wheelbase + bike.understeer_gradient * vx**2)
    swa = math.degrees(delta * veh.steering.ratio)
    sc, res = plant_run("seed000_ev", "dry_asphalt", kph, 4.0, "open_loop",
                        {"speed_kph": kph, "rate_hz": 1000.0,
                         "steer": {"kind": "step", "amplitude": swa, "start": 0.5, "rise_time": 0.02}},
                        stiff=stiff, camber=False)
    t = res["t"]
    sel = t >= 0.4
    tt = t[sel] - t[sel][0]
    steer = 0.5 * (res["steer_fl"] + res["steer_fr"])[sel]
    r = res["yaw_rate"][sel]
    v_mean = float(res["vx"][sel].mean())
    ref = yaw_transfer(bike, v_mean)
    # T (the zero) held at the bicycle model's value: a free T makes the fit ill-posed.
    fit = fit_yaw_transfer(tt, steer, r, v_mean, ref, zero_time_constant=ref.zero_time_constant)
    fit_free = fit_yaw_transfer(tt, steer, r, v_mean, ref)
    # Consistency: the same fit on the bicycle model's own response to the same steer input
    # must return its analytic wn, zeta.
    fit_self = fit_yaw_transfer(tt, steer, ref.step_response(tt, steer), v_mean,
                                YawTransfer(v_mean, 1.3 * ref.gain, 0.7 * ref.natural_frequency,
                                            1.4 * ref.damping, ref.zero_time_constant),
                                zero_time_constant=ref.zero_time_constant)
    last = t >= t[-1] - 1.0
    gain = float(res["yaw_rate"][last].mean() / (0.5 * (res["steer_fl"] + res["steer_fr"])[last]).mean())
    return {"ref": ref, "fit": fit, "fit_free": fit_free, "fit_self": fit_self, "gain": gain, "t": tt, "steer": steer, "r": r,
            "max_ay": float(np.max(np.abs(res["ay"]))), "res": res}


def check_linear(out_dir: Path | None, quick: bool) -> CheckResult:
    t0 = time.perf_counter()
    rows, plots, measured, ok = [], [], {}, True
    runs = {}
    for stiff in (False, True):
        tag = "stiff suspension" if stiff else "nominal suspension"
        d = linear_step(stiff=stiff)
        runs[stiff] = d
        ref, fit = d["ref"], d["fit"]
        wn_e = fit.natural_frequency / ref.natural_frequency - 1
        z_e = fit.damping / ref.damping - 1
        g_e = d["gain"] / ref.gain - 1
        rr = [Row(f"{tag}: natural frequency wn [rad/s] (fit, T held at the model's)", fit.natural_frequency,
                  ref.natural_frequency, wn_e, "within 10 %", abs(wn_e) <= 0.10),
              Row(f"{tag}: damping ratio zeta [-] (fit, T held)", fit.damping, ref.damping, z_e, "within 10 %", abs(z_e) <= 0.10),
              Row(f"{tag}: steady yaw gain r/delta [1/s]", d["gain"], ref.gain, g_e, "within 5 %", abs(g_e) <= 0.05),
              Row(f"{tag}: max |ay| [m/s^2]", d["max_ay"], "< 2", None, "< 2 m/s^2", d["max_ay"] < 2.0)]
        ok &= all(r.passed for r in rr)
        ff = d["fit_free"]
        rr.append(Row(f"{tag}: wn, zeta, T with T free (ill-conditioned, not judged)", ff.natural_frequency,
                      f"zeta {ff.damping:.3f}, T {ff.zero_time_constant:.4f} s (model {ref.damping:.3f}, "
                      f"{ref.zero_time_constant:.4f} s)", ff.natural_frequency / ref.natural_frequency - 1, "reported", None))
        rows += rr
        measured.update({f"wn_error.{'stiff' if stiff else 'nominal'}": wn_e,
                         f"zeta_error.{'stiff' if stiff else 'nominal'}": z_e,
                         f"gain_error.{'stiff' if stiff else 'nominal'}": g_e})
    fs, ref = runs[False]["fit_self"], runs[False]["ref"]
    self_e = max(abs(fs.natural_frequency / ref.natural_frequency - 1), abs(fs.damping / ref.damping - 1))
    rows.append(Row("consistency: the fit on the bicycle model's own simulated response, max |wn, zeta error|",
                    self_e, 0.0, self_e, "<= 1e-4", self_e <= 1e-4))
    ok &= self_e <= 1e-4
    if out_dir is not None:
        d, dn = runs[True], runs[False]
        tt, ref = dn["t"], dn["ref"]
        panels = [("yaw rate [rad/s]", [("vehsim nominal", tt, dn["r"], "b-"), ("vehsim stiff", d["t"], d["r"], "g-"),
                                        ("bicycle model (analytic)", tt, ref.step_response(tt, dn["steer"]), "r--"),
                                        ("2nd-order fit to vehsim nominal", tt, dn["fit"].step_response(tt, dn["steer"]), "k:")]),
                  ("road-wheel angle [deg]", [("vehsim steer", tt, np.degrees(dn["steer"]), "b-")])]
        plots.append(_plot(out_dir / "linear_range.png", "Yaw-rate step response at 80 km/h vs the linear bicycle model", tt, panels))
    return CheckResult("4. Linear range vs bicycle model (80 km/h, |ay| < 2 m/s^2)",
                       "vehsim.reference.bicycle on vehsim.linear.BicycleModel.from_vehicle(aligning=True); camber off",
                       "wn, zeta within 10 %, steady gain within 5 % (nominal and stiff suspension)", ok,
                       measured, rows, plots, runtime=time.perf_counter() - t0,
                       notes="wn and zeta come from a least-squares fit of G (1 + T s) / (s^2/wn^2 + 2 zeta s/wn + 1) to the "
                             "step response with the zero's time constant T held at the bicycle model's analytic value: with T "
                             "free the fit is ill-conditioned (T and wn trade off along a valley of near-equal residuals; the "
                             "free fit is reported). The same fit applied to the bicycle model's own simulated response returns "
                             "its analytic wn, zeta (consistency row).")


# ---------------------------------------------------------------------------------------------
# Check 5: coast-down
# ---------------------------------------------------------------------------------------------
def coastdown_reference(vehicle, tyre, v: float) -> float:
    """dv/dt [m/s^2] of free rolling at speed v: -(0.5 rho CdA v^2 + sum |My| / Rl) / m_eff,
    m_eff = m + sum Iw / (Rl Re), My, Re at the static loads, Rl the loaded radius."""
    from vehsim.model import static_deflection
    from vehsim.tyre.magic_formula import effective_rolling_radius

    loads = vehicle.static_wheel_loads
    rl = np.array([tyre.unloaded_radius * tyre.param("Q_RE0") - static_deflection(tyre, fz) for fz in loads])
    re = np.array([effective_rolling_radius(tyre.p, fz, v / tyre.unloaded_radius, 0.0) for fz in loads])
    my = tyre.evaluate(loads, 0.0, 0.0, 0.0, 0.0, v, use_mode=111)["My"]
    drag = 0.5 * vehicle.aero.air_density * vehicle.aero.drag_area * v * v
    m_eff = vehicle.mass.total + np.sum(vehicle.wheel.spin_inertia / (rl * re))
    return float(-(drag + np.sum(np.abs(my) / rl)) / m_eff)


def check_coastdown(out_dir: Path | None, quick: bool) -> CheckResult:
    t0 = time.perf_counter()
    dur = 3.0 if quick else 10.0
    sc, res = plant_run("seed000_ev", "dry_asphalt", 100.0, dur, "open_loop", {"rate_hz": 1000.0})
    t, vx = res["t"], res["vx"]
    rows, ok = [], True
    decel_m, decel_r, tm = [], [], []
    edges = np.arange(0.5, dur - 0.49, 0.5 if quick else 1.0)
    for a, b in zip(edges[:-1], edges[1:]):
        w = (t >= a) & (t < b)
        slope = np.polyfit(t[w], vx[w], 1)[0]
        ref = coastdown_reference(sc.vehicle, sc.tyre, float(vx[w].mean()))
        decel_m.append(slope)
        decel_r.append(ref)
        tm.append(0.5 * (a + b))
    decel_m, decel_r = np.array(decel_m), np.array(decel_r)
    err = decel_m / decel_r - 1
    worst = float(np.max(np.abs(err)))
    ok = worst <= 0.02
    for k in (0, len(err) - 1):
        rows.append(Row(f"dv/dt at {vx[(t >= tm[k] - 0.25) & (t < tm[k] + 0.25)].mean() * 3.6:.1f} km/h [m/s^2]",
                        float(decel_m[k]), float(decel_r[k]), float(err[k]), "within 2 %", abs(err[k]) <= 0.02))
    rows.append(Row(f"worst relative error over {len(err)} windows", worst, 0.0, worst, "<= 0.02", ok))
    plots = []
    if out_dir is not None:
        tm_ = np.array(tm)
        panels = [("dv/dt [m/s^2]", [("vehsim (window fit)", tm_, decel_m, "bo-"),
                                     ("drag + rolling resistance (analytic)", tm_, decel_r, "r--")]),
                  ("speed [m/s]", [("vehsim", t, vx, "b-")])]
        plots.append(_plot(out_dir / "coastdown.png", "Coast-down from 100 km/h, seed000_ev", t, panels))
    return CheckResult("5. Coast-down from 100 km/h",
                       "analytic: m_eff dv/dt = -(0.5 rho CdA v^2 + sum |My|/Rl), m_eff = m + sum Iw/(Rl Re)",
                       "within 2 %", ok, {"worst_error": worst}, rows, plots, runtime=time.perf_counter() - t0)


# ---------------------------------------------------------------------------------------------
# Check 6: energy balance
# ---------------------------------------------------------------------------------------------
def energy_balance(duration: float = 6.0, steer_deg: float = 40.0, omit: tuple[str, ...] = ()):
    """Coasting run (motors and brakes off) with a steering sine: mechanical energy change vs
    the work of the modelled dissipative terms, from the recorded channels.

    E = 1/2 m (vx^2 + vy^2 + vz^2) + 1/2 (Ix p^2 + Iy q^2 + Iz r^2) + 1/2 sum Iw omega^2
        + 1/2 sum m_u q'^2 + m g z + suspension springs + anti-roll bars + tyre vertical springs;
    dissipation: drag k V^3, rolling resistance -My omega, tyre slip power
    -(Fx (Vx - omega Rl) + Fy Vy) with the contact-point velocities Vx = omega Re / (1 + kappa),
    Vy = |Vx| tan(alpha), the aligning moments' work -Mz (r + omega sin(gamma)) (the cambered
    wheel's spin has the component omega sin(gamma) about the road normal: about 3 % of the
    energy of the 40 deg steered coast goes there), the overturning moments' -Mx p, dampers
    c q'^2 and the tyre's vertical damping. Approximations: Ix, Iy are the sprung mass's; the unsprung masses'
    cross terms with the body rotation are left out (small for a 5 cm travel); Rl from the
    static vertical law at the recorded Fz.
    """
    from vehsim.model import corner_geometry
    from vehsim.tyre.magic_formula import vertical_force
    from vehsim.vehicle import GRAVITY

    sc, res = plant_run("seed000_ev", "dry_asphalt", 100.0, duration, "open_loop",
                        {"rate_hz": 1000.0, "steer": {"kind": "sine", "amplitude": steer_deg, "frequency": 0.5,
                                                      "start": 0.5, "cycles": 2}})
    veh, tyre = sc.vehicle, sc.tyre
    geo = corner_geometry(veh, tyre)
    t = res["t"]
    dt = t[1] - t[0]
    W = ("fl", "fr", "rl", "rr")
    mu_ = veh.unsprung_masses
    q = np.column_stack([res[f"susp_travel_{w}"] for w in W])
    qd = np.gradient(q, dt, axis=0)
    om = np.column_stack([res[f"omega_{w}"] for w in W])
    fz = np.column_stack([res[f"fz_{w}"] for w in W])
    ke = (0.5 * veh.mass.total * (res["vx"] ** 2 + res["vy"] ** 2 + res["vz"] ** 2)
          + 0.5 * (veh.mass.roll_inertia * res["roll_rate"] ** 2 + veh.mass.pitch_inertia * res["pitch_rate"] ** 2
                   + veh.mass.yaw_inertia * res["yaw_rate"] ** 2)
          + 0.5 * veh.wheel.spin_inertia * (om ** 2).sum(axis=1) + 0.5 * (mu_ * qd ** 2).sum(axis=1))
    pe = veh.mass.total * GRAVITY * res["z"]
    k = np.array([veh.suspension.front.wheel_rate] * 2 + [veh.suspension.rear.wheel_rate] * 2)
    c = np.array([veh.suspension.front.damping] * 2 + [veh.suspension.rear.damping] * 2)
    qref = -(geo.static_loads - mu_ * GRAVITY) / k
    springs = 0.5 * (k * (q - qref) ** 2).sum(axis=1)
    springs += 0.5 * veh.suspension.front.anti_roll * (q[:, 0] - q[:, 1]) ** 2
    springs += 0.5 * veh.suspension.rear.anti_roll * (q[:, 2] - q[:, 3]) ** 2
    # tyre vertical spring energy: integral of the static law up to the deflection carrying Fz
    rho_grid = np.linspace(0.0, 0.1, 4001)
    f_grid = np.array([vertical_force(tyre.p, r_, 0, 0, 0, 0, 0, 0) for r_ in rho_grid])
    e_grid = np.concatenate([[0.0], np.cumsum(0.5 * (f_grid[1:] + f_grid[:-1]) * np.diff(rho_grid))])
    rho = np.interp(fz, f_grid, rho_grid)
    tyre_pe = np.interp(rho, rho_grid, e_grid).sum(axis=1)
    energy = ke + pe + springs + tyre_pe

    rl = tyre.unloaded_radius * tyre.param("Q_RE0") - rho
    re = np.column_stack([res[f"re_{w}"] for w in W])
    kap = np.column_stack([res[f"kappa_{w}"] for w in W])
    alp = np.column_stack([res[f"alpha_{w}"] for w in W])
    fx = np.column_stack([res[f"fx_{w}"] for w in W])
    fy = np.column_stack([res[f"fy_{w}"] for w in W])
    my = np.column_stack([res[f"my_{w}"] for w in W])
    mz = np.column_stack([res[f"mz_{w}"] for w in W])
    vxc = om * re / (1.0 + kap)
    vyc = np.abs(vxc) * np.tan(alp)
    gam = np.column_stack([res[f"gamma_{w}"] for w in W])
    mx = np.column_stack([res[f"mx_{w}"] for w in W])
    # Power of the tyre wrench on the wheel: F . v of the wheel material at the contact point
    # (Fx (Vx - omega Rl) + Fy Vy; Fz's part is the tyre spring and damper) + M . omega_wheel
    # with omega_wheel = carrier rate + omega a: Mz times n . omega_wheel = (yaw rate + steer
    # rate) + omega sin(gamma) (a cambered wheel's spin has a component about the road
    # normal), Mx times the roll rate, My times omega cos(gamma). The Mz steer-rate part is
    # returned by the steering servo holding the knuckle (its work on the car is -Mz steer
    # rate), so it is left out of both sides.
    p_slip = -(fx * (vxc - om * rl) + fy * vyc).sum(axis=1) - mz.sum(axis=1) * res["yaw_rate"]
    if "camber_spin" not in omit:  # ``omit`` exists so a test can show the budget failing
        p_slip = p_slip - (mz * om * np.sin(gam)).sum(axis=1)
    p_slip = p_slip - mx.sum(axis=1) * res["roll_rate"]
    p_rr = -(my * om * np.cos(gam)).sum(axis=1)
    v_h = np.hypot(res["vx"], res["vy"])
    p_drag = 0.5 * veh.aero.air_density * veh.aero.drag_area * v_h ** 3
    p_damp = (c * qd ** 2).sum(axis=1) + tyre.vertical_damping * (np.gradient(rho, dt, axis=0) ** 2).sum(axis=1)
    from scipy.integrate import cumulative_trapezoid as ctz
    parts = {"drag": ctz(p_drag, t, initial=0), "rolling resistance": ctz(p_rr, t, initial=0),
             "tyre slip": ctz(p_slip, t, initial=0), "dampers": ctz(p_damp, t, initial=0)}
    dissipated = sum(parts.values())
    lost = energy[0] - energy
    return {"t": t, "lost": lost, "dissipated": dissipated, "parts": parts,
            "residual": float((lost[-1] - dissipated[-1]) / dissipated[-1]), "res": res}


def check_energy(out_dir: Path | None, quick: bool) -> CheckResult:
    t0 = time.perf_counter()
    d = energy_balance(4.0 if quick else 6.0)
    r = d["residual"]
    rows = [Row("energy lost (E0 - E) [kJ]", float(d["lost"][-1]) / 1e3, float(d["dissipated"][-1]) / 1e3,
                r, "residual / dissipated within 1 %", abs(r) <= 0.01)]
    for k, v in d["parts"].items():
        rows.append(Row(f"work of {k} [kJ]", float(v[-1]) / 1e3, "-", None, "reported", None))
    plots = []
    if out_dir is not None:
        t = d["t"]
        panels = [("energy [kJ]", [("E0 - E (vehsim state)", t, d["lost"] / 1e3, "b-"),
                                   ("work of drag + RR + slip + dampers", t, d["dissipated"] / 1e3, "r--")]
                   + [(f"work of {k}", t, v / 1e3, ":") for k, v in d["parts"].items()]),
                  ("residual [% of dissipated]", [("residual", t[t > 0.5], 100 * (d["lost"] - d["dissipated"])[t > 0.5]
                                                   / d["dissipated"][t > 0.5], "k-")])]
        plots.append(_plot(out_dir / "energy.png", "Energy balance: coasting from 100 km/h with a steering sine", t, panels))
    return CheckResult("6. Energy balance (motors and brakes off)",
                       "energy of the recorded state vs the integrated power of drag, rolling resistance (My omega), "
                       "tyre slip (Fx vsx + Fy vsy + Mz (r + omega sin gamma) + Mx p) and dampers",
                       "residual within 1 % of the dissipated energy", abs(r) <= 0.01, {"residual": r}, rows, plots,
                       runtime=time.perf_counter() - t0)


# ---------------------------------------------------------------------------------------------
# Suite and report
# ---------------------------------------------------------------------------------------------
CHECKS = (check_planar7, check_quarter_car, check_acceleration, check_linear, check_coastdown, check_energy)


def run_suite(quick: bool = False, out_dir: Path | None = None) -> list[CheckResult]:
    """Run every check; with ``out_dir``, plots go there."""
    results = []
    for check in CHECKS:
        try:
            results.append(check(out_dir, quick))
        except Exception as exc:  # a check that crashes is a failed check, reported as such
            results.append(CheckResult(check.__name__, "-", "-", False, notes=f"{type(exc).__name__}: {exc}"))
    return results


def _fmt(x) -> str:
    if x is None:
        return ""
    if isinstance(x, str):
        return x
    if isinstance(x, bool):
        return "yes" if x else "no"
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    return f"{x:.4g}"


def write_report(results: list[CheckResult], out_dir: Path, quick: bool, wall: float) -> Path:
    from vehsim import __version__
    from vehsim.output import package_versions

    lines = ["# vehsim validation report", "",
             f"vehsim {__version__}, mode {'quick' if quick else 'full'}, {time.strftime('%Y-%m-%d %H:%M:%S')}, "
             f"wall time {wall:.0f} s.", "",
             "Versions: " + ", ".join(f"{k} {v}" for k, v in package_versions().items()), "",
             "| check | result | runtime [s] |", "|---|---|---|"]
    for r in results:
        lines.append(f"| {r.name} | {'PASS' if r.passed else 'FAIL'} | {r.runtime:.1f} |")
    for r in results:
        lines += ["", f"## {r.name}: {'PASS' if r.passed else 'FAIL'}", "", f"Reference: {r.reference}.", "",
                  f"Tolerance: {r.tolerance}.", ""]
        if r.notes:
            lines += [r.notes, ""]
        if r.rows:
            lines += ["| quantity | vehsim | reference | error | tolerance | pass |", "|---|---|---|---|---|---|"]
            for row in r.rows:
                p = "" if row.passed is None else ("PASS" if row.passed else "FAIL")
                lines.append(f"| {row.quantity} | {_fmt(row.measured)} | {_fmt(row.reference)} | {_fmt(row.error)} "
                             f"| {row.tolerance} | {p} |")
        for p in r.plots:
            lines += ["", f"![{p.stem}]({p.name})"]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def main(out_dir: Path, quick: bool = False) -> int:
    """Run the suite, write ``out_dir/report.md`` and the PNG plots; 0 if every check passes."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = run_suite(quick, out_dir)
    write_report(results, out_dir, quick, time.perf_counter() - t0)
    for r in results:
        print(f"{'PASS' if r.passed else 'FAIL'}  {r.name}  ({r.runtime:.1f} s)")
    return 0 if all(r.passed for r in results) else 1


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="vehsim validation suite")
    ap.add_argument("--out", default="runs/validate")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    raise SystemExit(main(Path(a.out), a.quick))
