"""The ground-frame channels against kinematics: heading_rate (d yaw/dt) and the ground-plane
accelerations ax_ground, ay_ground, which ground-fixed references compare, beside the body-axis
yaw_rate and the rolled chassis-frame ay.

Reference: a car on a circle of radius R at speed V with constant roll phi and pitch theta. Its
heading turns at Omega = V / R and its CG accelerates by V^2 / R towards the centre, whatever
the body's attitude; the Z-Y-X Euler kinematics give its body rates q = Omega sin(phi) cos(theta),
r = Omega cos(phi) cos(theta) (p = -Omega sin(theta)). Tolerances: 1e-12 for the exact
kinematics, 0.1 % for the 50 ms Savitzky-Golay derivative of a 1 kHz record.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehsim.derived import ground_plane_acceleration, heading_rate


def _circle(radius=40.0, speed=15.0, roll=math.radians(6.0), pitch=math.radians(-1.0), rate=1000.0, duration=4.0):
    t = np.arange(int(duration * rate) + 1) / rate
    omega = speed / radius
    yaw = omega * t
    n = t.size
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    # world velocity (V cos psi, V sin psi, 0) into the chassis frame: R^T v, R = Rz Ry Rx
    vwx, vwy = speed * np.cos(yaw), speed * np.sin(yaw)
    cy, sy = np.cos(yaw), np.sin(yaw)
    vh = cy * vwx + sy * vwy          # along the heading (= V)
    vl = -sy * vwx + cy * vwy         # across (= 0)
    vx = cp * vh - 0.0 * vl
    vy = sr * sp * vh + cr * vl
    vz = cr * sp * vh - sr * vl
    return {"t": t, "roll": np.full(n, roll), "pitch": np.full(n, pitch), "yaw": yaw,
            "vx": vx, "vy": vy, "vz": vz, "roll_rate": np.full(n, -omega * sp),
            "pitch_rate": np.full(n, omega * sr * cp), "yaw_rate": np.full(n, omega * cr * cp)}, omega, speed


def test_heading_rate_is_the_heading_s_rate_not_the_body_axis_rate():
    ch, omega, _ = _circle()
    hr = heading_rate(ch["roll"], ch["pitch"], ch["pitch_rate"], ch["yaw_rate"])
    np.testing.assert_allclose(hr, omega, rtol=1e-12)
    # the body-axis yaw rate is cos(roll) cos(pitch) of it: 0.56 % low at 6 deg of roll
    assert ch["yaw_rate"][0] / omega == pytest.approx(math.cos(math.radians(6.0)) * math.cos(math.radians(-1.0)))


def test_ground_plane_acceleration_is_centripetal_whatever_the_attitude():
    ch, omega, speed = _circle()
    ax_g, ay_g = ground_plane_acceleration(ch)
    inner = slice(100, -100)
    np.testing.assert_allclose(ay_g[inner], speed * omega, rtol=1e-3)        # V^2 / R to the left
    np.testing.assert_allclose(ax_g[inner], 0.0, atol=1e-3 * speed * omega)


def test_a_run_records_the_ground_frame_channels():
    """A real step steer: in the steady state the ground-plane ay equals the path's V^2 / R
    (speed times heading rate, within 1 %) and is the rolled chassis ay times 1 / cos(roll)
    (within 0.5 %)."""
    import vehsim
    from conftest import SCENARIOS
    res = vehsim.run(vehsim.load_scenario(SCENARIOS / "step_steer.toml", duration=5.0))
    k = res["t"] > 4.0
    for name in ("heading_rate", "ax_ground", "ay_ground"):
        assert name in res.channels and np.isfinite(res[name]).all()
    v = np.hypot(res["vx"], res["vy"])[k]
    np.testing.assert_allclose(res["ay_ground"][k], v * res["heading_rate"][k], rtol=0.01)
    ratio = np.mean(res["ay_ground"][k] / res["ay"][k])
    assert ratio == pytest.approx(1.0 / math.cos(np.mean(res["roll"][k])), abs=0.005)
