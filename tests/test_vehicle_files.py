"""Building a vehicle from files as a new user does (issue 18's rough edges): bundled names in
the Python API, a vehicle file's tyre path relative to the vehicle file (and errors that name
it), and what ``vehsim info`` says of the car's handling."""

from __future__ import annotations

import math
import shutil

import pytest

import vehsim
from conftest import REPO, SCENARIOS
from vehsim.errors import ConfigError
from vehsim.linear import NEUTRAL_SPEED_KPH, handling_character


def test_the_api_resolves_bundled_scenario_names_as_the_cli():
    sc = vehsim.load_scenario("step_steer", duration=0.5)
    assert sc.source == str(SCENARIOS / "step_steer.toml") and sc.file.duration == 0.5
    with pytest.raises(ConfigError, match="scenario file not found; bundled: .*step_steer"):
        vehsim.load_scenario("no_such_scenario")


def _vehicle_with_tyre(tmp_path, tyre_field: str):
    """tmp/cars/my_car.toml (seed000_ev with ``wheel.tyre = tyre_field``) and a scenario in
    tmp/scen naming it by a relative path."""
    cars = tmp_path / "cars"
    (cars / "tyres").mkdir(parents=True)
    text = (REPO / "models" / "vehicles" / "seed000_ev.toml").read_text()
    text = text.replace('tyre = "ev_225_55R17"', f'tyre = "{tyre_field}"')
    assert f'tyre = "{tyre_field}"' in text
    (cars / "my_car.toml").write_text(text)
    shutil.copy(REPO / "models" / "tyres" / "ev_225_55R17.tir", cars / "tyres" / "my_tyre.tir")
    scen = tmp_path / "scen"
    scen.mkdir()
    body = (SCENARIOS / "step_steer.toml").read_text().replace('vehicle = "seed000_ev"',
                                                                 'vehicle = "../cars/my_car.toml"')
    (scen / "s.toml").write_text(body)
    return scen / "s.toml"


def test_a_vehicle_files_tyre_path_is_relative_to_the_vehicle_file(tmp_path, monkeypatch):
    path = _vehicle_with_tyre(tmp_path, "tyres/my_tyre.tir")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)               # not the vehicle's folder, not the scenario's
    sc = vehsim.load_scenario(path)
    assert sc.tyre.name == "my_tyre" or "my_tyre" in str(sc.tyre.source)


def test_a_missing_vehicle_tyre_names_the_vehicle_file_and_field(tmp_path, monkeypatch):
    path = _vehicle_with_tyre(tmp_path, "tyres/missing.tir")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError) as err:
        vehsim.load_scenario(path)
    text = str(err.value)
    assert "my_car.toml" in text and "wheel.tyre" in text and "tyres/missing.tir" in text
    assert "folder of my_car.toml" in text


def test_handling_character_from_the_understeer_gradient():
    wheelbase = 2.7
    assert handling_character(0.0, wheelbase) == ("neutral", None)
    # a gradient whose speed sqrt(L/|K|) is beyond any car's speed is neutral, not 209,294 km/h
    k_tiny = wheelbase / (2.0 * NEUTRAL_SPEED_KPH / 3.6) ** 2
    assert handling_character(k_tiny, wheelbase) == ("neutral", None)
    k = 0.0025  # rad / (m/s^2), a mild understeer
    kind, v = handling_character(k, wheelbase)
    assert kind == "understeer" and v == pytest.approx(math.sqrt(wheelbase / k) * 3.6)
    kind, v = handling_character(-k, wheelbase)
    assert kind == "oversteer" and v == pytest.approx(math.sqrt(wheelbase / k) * 3.6)


def test_vehsim_info_says_understeer_with_its_characteristic_speed(capsys):
    import json

    from vehsim.cli import main
    assert main(["info", "seed000_ev", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["handling"] == f"understeer, characteristic speed {info['characteristic_speed_kph']:.0f} km/h"
    assert info["critical_speed_kph"] is None
