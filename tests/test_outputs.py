"""Run outputs: the channel contract in timeseries.parquet, metrics.json, run.rrd."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest

import vehsim
from conftest import SCENARIOS
from vehsim import channels as ch

REQUIRED_TRUTH = ("t x y z roll pitch yaw vx vy vz roll_rate pitch_rate yaw_rate ax ay beta speed").split()
REQUIRED_WHEEL = ("omega kappa alpha fx fy fz mz mu_road steer susp_travel torque_motor torque_cmd "
                  "torque_brake").split()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    sc = vehsim.load_scenario(SCENARIOS / "step_steer.toml", duration=2.0)
    res = vehsim.run(sc, out)
    assert res.ok
    return out, res


def test_parquet_holds_the_channel_contract(run_dir):
    out, res = run_dir
    table = pq.read_table(out / "timeseries.parquet")
    names = set(table.column_names)
    for n in REQUIRED_TRUTH:
        assert n in names, n
    for q in REQUIRED_WHEEL:
        for w in ch.WHEEL_SUFFIXES:
            assert f"{q}_{w}" in names, (q, w)
    prefixes = {n.split(".")[0] for n in names if "." in n}
    assert prefixes == {"sensor", "driver", "cmd"}  # no estimator in this scenario
    t = table.column("t").to_numpy()
    assert t.size == 2000 and np.allclose(np.diff(t), 1e-3)
    # Held ECU channels: the command updates at 100 Hz and is constant in between.
    swa = table.column("driver.steering_wheel_angle").to_numpy()
    assert np.all(swa[1010:1019] == swa[1010])
    assert swa[-1] == pytest.approx(math.radians(30.0))


def test_metrics_json(run_dir):
    out, _ = run_dir
    m = json.loads((out / "metrics.json").read_text())
    for key in ("scenario", "vehicle", "tyre", "seed", "versions", "wall_time", "real_time_factor",
                "status", "failure", "metrics"):
        assert key in m, key
    assert m["status"] == "ok" and m["failure"] is None
    for key in ("max_abs_ay", "max_abs_beta", "max_abs_yaw_rate", "distance", "final_speed"):
        assert set(m["metrics"][key]) == {"value", "unit"}
    assert m["versions"]["mujoco"] and m["vehicle"] == "seed000_ev"
    # distance = the integral of the recorded speed (the run holds about 80 km/h)
    table = pq.read_table(out / "timeseries.parquet")
    speed = table.column("speed").to_numpy()
    assert m["metrics"]["distance"]["value"] == pytest.approx(speed.sum() * 1e-3, rel=2e-3)
    assert speed[-1] == pytest.approx(80 / 3.6, rel=0.02)


def test_rrd_written(run_dir):
    out, _ = run_dir
    assert (out / "run.rrd").stat().st_size > 10_000


def test_result_api(run_dir):
    _, res = run_dir
    assert res["yaw_rate"].shape == res["t"].shape
    assert res.to_arrow().num_rows == res["t"].size
    assert set(res.paths) == {"parquet", "timing", "rrd", "metrics"}


def test_derived_channels(run_dir):
    """yaw_rate_ref and beta_rate are in the parquet, with the contract's units; the reference is
    the one the yaw-rate error metric uses (max |r - r_ref| where vx > 1 m/s)."""
    out, res = run_dir
    table = pq.read_table(out / "timeseries.parquet")
    for name in ("yaw_rate_ref", "beta_rate"):
        assert name in table.column_names and ch.UNITS[name] == "rad/s"
    r, ref, vx = (table.column(n).to_numpy() for n in ("yaw_rate", "yaw_rate_ref", "vx"))
    m = json.loads((out / "metrics.json").read_text())["metrics"]
    assert m["yaw_rate_error_max"]["value"] == pytest.approx(np.max(np.abs(r - ref)[vx > 1.0]), rel=1e-12)
    # step steer at 80 km/h: steady reference = linear bicycle gain x delta (below the mu bound)
    assert ref[-1] == pytest.approx(res["yaw_rate"][-1], rel=0.25)
    beta, rate, t = (table.column(n).to_numpy() for n in ("beta", "beta_rate", "t"))
    # the smoothed derivative integrates back to beta (it only spreads a step over its 50 ms window)
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))))
    np.testing.assert_allclose(beta[0] + integral, beta, atol=0.02 * np.max(np.abs(beta)))
    assert np.max(np.abs(beta)) > 0.005


def test_beta_rate_filter():
    """Savitzky-Golay derivative: within 1 % of the exact derivative at 1 Hz and zero phase;
    -3 dB between 10 and 12 Hz; no spike where beta wraps at +-pi (reversing)."""
    from vehsim.derived import beta_rate

    t = np.arange(0.0, 10.0, 1e-3)
    mid = slice(1000, -1000)
    r = beta_rate(t, 0.05 * np.sin(2 * np.pi * t))
    np.testing.assert_allclose(r[mid], 0.05 * 2 * np.pi * np.cos(2 * np.pi * t[mid]), atol=0.01 * 0.05 * 2 * np.pi)
    for f, lo, hi in ((10.0, 0.708, 1.0), (12.0, 0.0, 0.708)):
        gain = np.max(np.abs(beta_rate(t, np.sin(2 * np.pi * f * t))[mid])) / (2 * np.pi * f)
        assert lo < gain < hi, (f, gain)
    wrapped = np.angle(np.exp(1j * (np.pi - 0.01 + 0.02 * t)))  # crosses +pi -> -pi at t = 0.5 s
    np.testing.assert_allclose(beta_rate(t, wrapped), 0.02, atol=1e-9)
    assert beta_rate(t[:3], np.array([0.0, 0.1, 0.2])) == pytest.approx([100.0] * 3)
    assert beta_rate(t[:1], np.zeros(1)).shape == (1,)


@pytest.mark.parametrize("n, length", [(10000, 61), (200, 61), (61, 61), (9, 5)])
def test_savgol_derivative_is_scipys(n, length):
    """The Savitzky-Golay derivative written in vehsim.derived (scipy.signal is slow to
    import) against scipy's own, edges included (mode "interp")."""
    from scipy.signal import savgol_filter

    from vehsim.derived import savgol_derivative
    rng = np.random.default_rng(3)
    y = np.cumsum(rng.standard_normal(n)) * 1e-3 + np.sin(np.arange(n) * 0.01)
    np.testing.assert_allclose(savgol_derivative(y, length, 2, 1e-3),
                               savgol_filter(y, length, 2, deriv=1, delta=1e-3, mode="interp"),
                               rtol=1e-9, atol=1e-9)


def test_stability_band_from_the_scenario():
    """``[stability_band]`` (seed 000 eq 32 with constant A, B1, B2) adds the phase-plane
    excursion: a band narrower than the lane change's A beta + beta_dot leaves time outside,
    and the time outside equals the samples where the recorded beta, beta_rate leave it."""
    from vehsim.errors import ConfigError

    band = {"stability_band.slope": 9.55, "stability_band.lower": -0.02, "stability_band.upper": 0.02}
    res = vehsim.run(vehsim.load_scenario(SCENARIOS / "dlc_72_mu0p5.toml", duration=6.0, **band))
    m = res.metrics["metrics"]
    s = 9.55 * res["beta"] + res["beta_rate"]
    outside = (s > 0.02) | (s < -0.02)
    dt = res["t"][1] - res["t"][0]
    assert m["phase_plane_time_outside"]["value"] == pytest.approx(np.count_nonzero(outside) * dt, rel=1e-6)
    assert m["phase_plane_time_outside"]["value"] > 0.1
    assert m["phase_plane_max_excess"]["value"] == pytest.approx(np.max(np.abs(s)) - 0.02, rel=1e-9)
    with pytest.raises(ConfigError, match="stability_band.lower"):
        vehsim.load_scenario(SCENARIOS / "dlc_72_mu0p5.toml", **dict(band, **{"stability_band.lower": 0.5}))


def test_estimator_metrics_against_a_known_answer():
    """An estimate with a known error (MuGuess: mu = 1 - 0.5 exp(-t / 0.5) at 100 Hz on dry
    asphalt, mu 1.0) gets error and convergence metrics: max |e| = 0.5, converged (|e| < 0.05)
    at 0.5 ln 10 = 1.151 s after the first estimate, within one 10 ms estimator period."""
    sc = vehsim.load_scenario(SCENARIOS / "step_steer.toml", duration=3.0,
                              **{"estimator.name": "plugins_for_tests:MuGuess"})
    m = vehsim.run(sc).metrics["metrics"]
    for w in ("fl", "fr", "rl", "rr"):
        assert m[f"est_mu_guess_mu_{w}_error_max"] == {"value": pytest.approx(0.5, abs=1e-9), "unit": "-"}
        assert m[f"est_mu_guess_mu_{w}_convergence_time"]["value"] == pytest.approx(0.5 * math.log(10), abs=0.011)
        assert 0 < m[f"est_mu_guess_mu_{w}_error_rms"]["value"] < 0.5


def test_stability_band_needs_all_three_parameters():
    from vehsim.errors import ConfigError

    with pytest.raises(ConfigError, match="slope, lower and upper together.*missing: slope"):
        vehsim.load_scenario(SCENARIOS / "dlc_72_mu0p5.toml",
                             **{"stability_band.lower": -0.1, "stability_band.upper": 0.1})
    assert vehsim.load_scenario(SCENARIOS / "dlc_72_mu0p5.toml").stability_band() is None
