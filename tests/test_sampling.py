"""Monte Carlo sampling in ``vehsim sweep`` (vehsim.sampling).

References and tolerances:
* Draws: 20 000 of each kind against the distribution's own moments, within 4 standard
  errors (uniform mean (a+b)/2 and variance (b-a)^2/12; normal mean and SD; integer bounds
  inclusive and every value drawn; choice frequencies 1/k); reproducible for a seed and
  independent per key (adding a field leaves the others' draws bit for bit).
* Parsing: every malformed distribution is a ConfigError naming --sample, the key and what is
  allowed.
* The sweep: one row per sample with its sampled values, status and metrics; the sampled speed
  is what the run started at (final_speed of a 0.4 s coast within 3 %); summary_stats.csv and
  distributions.png written; samples the scenario rejects are failed rows with the cause,
  counted, and the sweep's exit code 1.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from conftest import SCENARIOS
from vehsim.cli import _value, main
from vehsim.errors import ConfigError
from vehsim.sampling import draw_points, parse_sample

N = 20000


def test_draws_have_their_distributions_moments():
    d = {k: parse_sample(s, _value) for k, s in (("u", "a=uniform:0.3:1.0"), ("n", "b=normal:1412:70.6"),
                                                  ("i", "c=integer:1:6"), ("c", 'd=choice:"x","y","z"'))}
    pts = draw_points(list(d.values()), N, 11)
    u = np.array([p["a"] for p in pts])
    assert u.min() >= 0.3 and u.max() < 1.0
    assert abs(u.mean() - 0.65) < 4 * 0.7 / np.sqrt(12 * N)
    assert u.var() == pytest.approx(0.7**2 / 12, rel=0.05)
    x = np.array([p["b"] for p in pts])
    assert abs(x.mean() - 1412) < 4 * 70.6 / np.sqrt(N) and x.std() == pytest.approx(70.6, rel=0.03)
    i = np.array([p["c"] for p in pts])
    assert set(i.tolist()) == {1, 2, 3, 4, 5, 6} and all(isinstance(v, int) for v in i.tolist()[:10])
    counts = {k: sum(p["d"] == k for p in pts) / N for k in ("x", "y", "z")}
    assert all(abs(f - 1 / 3) < 4 * np.sqrt(2 / 9 / N) for f in counts.values()), counts


def test_draws_are_reproducible_and_independent_per_key():
    a = parse_sample("initial.speed_kph=uniform:30:50", _value)
    b = parse_sample("seed=integer:1:1000", _value)
    one = draw_points([a], 50, 3)
    two = draw_points([a, b], 50, 3)
    assert [p["initial.speed_kph"] for p in one] == [p["initial.speed_kph"] for p in two]
    assert draw_points([a, b], 50, 3) == two
    assert draw_points([a, b], 50, 4) != two


@pytest.mark.parametrize("item", ["a", "a=beta:1:2", "a=uniform:2:1", "a=uniform:1", "a=normal:1:-1",
                                  "a=integer:1.5:3", "a=choice:", "=uniform:0:1", "a=uniform:x:1",
                                  "a=normal:nan:1"])
def test_malformed_distributions_are_errors_naming_the_flag(item):
    with pytest.raises(ConfigError) as err:
        parse_sample(item, _value)
    assert "--sample" in str(err.value)


def test_monte_carlo_sweep_rows_stats_and_failed_samples(tmp_path, capsys):
    out = tmp_path / "mc"
    code = main(["sweep", str(SCENARIOS / "straight_coast.toml"), "--out", str(out), "--jobs", "2", "--quiet",
                 "--grid", "duration=0.4", "--sample", "initial.speed_kph=uniform:30:50",
                 "--sample", "seed=integer:1:1000", "--samples", "4", "--seed", "7"])
    assert code == 0
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    for r in rows:
        v = float(r["initial.speed_kph"])
        assert 30.0 <= v < 50.0 and 1 <= int(r["seed"]) <= 1000
        assert float(r["final_speed [m/s]"]) == pytest.approx(v / 3.6, rel=0.03)
    stats = {r["metric"]: r for r in csv.DictReader((out / "summary_stats.csv").open())}
    assert stats["final_speed [m/s]"]["n"] == "4" and stats["failed samples"]["n"] == "0"
    assert (out / "distributions.png").stat().st_size > 1000
    bad = tmp_path / "bad"
    code = main(["sweep", str(SCENARIOS / "straight_coast.toml"), "--out", str(bad), "--quiet",
                 "--grid", "duration=0.2", "--sample", "vehicle_set.mass.total=uniform:10:20", "--samples", "3"])
    assert code == 1
    rows = list(csv.DictReader((bad / "summary.csv").open()))
    assert len(rows) == 3 and all(r["status"] == "failed" and "mass" in r["failure"] for r in rows)
    stats = {r["metric"]: r for r in csv.DictReader((bad / "summary_stats.csv").open())}
    assert stats["failed samples"]["n"] == "3"


def test_sweep_needs_a_grid_or_a_sample(tmp_path, capsys):
    assert main(["sweep", str(SCENARIOS / "straight_coast.toml"), "--out", str(tmp_path / "x")]) == 2
    assert "--grid" in capsys.readouterr().err
    assert main(["sweep", str(SCENARIOS / "straight_coast.toml"), "--samples", "3",
                 "--grid", "duration=0.2", "--out", str(tmp_path / "y")]) == 2
    assert "--samples" in capsys.readouterr().err


def test_mass_scale_is_a_payload_on_the_car_not_the_ecu():
    import vehsim
    base = vehsim.load_scenario(SCENARIOS / "straight_coast.toml")
    sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", mass_scale=1.1)
    assert sc.vehicle.mass.total == pytest.approx(1.1 * base.vehicle.mass.total)
    assert sc.vehicle.mass.sprung - base.vehicle.mass.sprung == pytest.approx(0.1 * base.vehicle.mass.total)
    assert sc.calibration.vehicle.mass.total == base.calibration.vehicle.mass.total
    with pytest.raises(ConfigError) as err:
        vehsim.load_scenario(SCENARIOS / "straight_coast.toml", mass_scale=0.4)
    assert err.value.field == "mass_scale"


@pytest.mark.parametrize("scale", [0.85, 0.95, 1.1])
def test_mass_scale_scales_the_body_like_its_own_mass(scale):
    """Payload on (or off) the body, distributed like the body: the MuJoCo body's roll, pitch
    and own yaw inertia all scale with the sprung mass (so it stays a physical rigid body,
    A + B >= C, as the nominal car is), and the total yaw inertia is the corners' part plus the
    body's about the total CG (parallel axes), by hand here."""
    import numpy as np

    from vehsim.model import build_spec
    from vehsim.vehicle import WHEEL_DIAMETRAL_SHARE

    base = vehsim_scenario("dlc_72_mu0p8")
    sc = vehsim_scenario("dlc_72_mu0p8", mass_scale=scale)
    m0, m = base.vehicle.mass, sc.vehicle.mass
    ratio = m.sprung / m0.sprung
    assert m.total == pytest.approx(scale * m0.total)
    nominal = np.array(build_spec(base.vehicle, base.tyre)[0].body("chassis").inertia)
    scaled = np.array(build_spec(sc.vehicle, sc.tyre)[0].body("chassis").inertia)
    np.testing.assert_allclose(scaled, ratio * nominal, rtol=1e-12)
    xy, m_u = sc.vehicle.wheel_xy, sc.vehicle.unsprung_masses
    corners = (m_u * (xy ** 2).sum(axis=1)).sum() + 4 * WHEEL_DIAMETRAL_SHARE * sc.vehicle.wheel.spin_inertia
    body_cg = -(m_u[:, None] * xy).sum(axis=0) / m.sprung
    assert m.yaw_inertia == pytest.approx(corners + m.sprung * (body_cg @ body_cg) + scaled[2], rel=1e-12)


def vehsim_scenario(name, **overrides):
    import vehsim
    return vehsim.load_scenario(SCENARIOS / f"{name}.toml", **overrides)
