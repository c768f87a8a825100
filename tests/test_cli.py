"""The command line: run, list, info, tyre eval/plot/fit, bench."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from conftest import REPO, SCENARIOS
from vehsim.cli import main
from vehsim.linear import bicycle_model
from vehsim.tyre.magic_formula import MagicFormulaTyre
from vehsim.vehicle import load_vehicle

TYRE = REPO / "models" / "tyres" / "ev_225_55R17.tir"


def test_run_writes_the_three_outputs(tmp_path, capsys):
    code = main(["run", str(SCENARIOS / "straight_coast.toml"), "--out", str(tmp_path / "r"),
                 "--duration", "0.5", "--seed", "3", "--set", "initial.speed_kph=40"])
    assert code == 0
    text = capsys.readouterr().out
    assert "straight_coast: ok" in text
    for name in ("timeseries.parquet", "metrics.json", "run.rrd"):
        assert (tmp_path / "r" / name).is_file()
    m = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert m["seed"] == 3 and m["metrics"]["final_speed"]["value"] == pytest.approx(40 / 3.6, rel=0.02)


def test_run_bundled_scenario_by_name(tmp_path):
    assert main(["run", "straight_coast", "--out", str(tmp_path / "r"), "--duration", "0.2", "--quiet"]) == 0


def test_list(capsys):
    assert main(["list"]) == 0
    text = capsys.readouterr().out
    for word in ("seed000_ev", "evoque_ev", "ev_225_55R17", "split_mu_dry_snow", "step_steer",
                 "open_loop", "passthrough"):
        assert word in text


def test_info_json_matches_the_bicycle_model(capsys):
    assert main(["info", "seed000_ev", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    vehicle = load_vehicle("seed000_ev")
    tyre = MagicFormulaTyre.from_tir(TYRE)
    bike = bicycle_model(vehicle, tyre, aligning=True)
    assert info["mass_kg"] == 1412.0
    assert sum(info["static_wheel_loads_N"].values()) == pytest.approx(1412.0 * 9.81, rel=1e-4)
    assert info["characteristic_speed_kph"] == pytest.approx(bike.characteristic_speed * 3.6)
    assert info["understeer_gradient_deg_per_g"] > 0  # this car understeers
    # Cornering stiffness of a passenger tyre: 10 to 25 times the load per radian.
    c = info["cornering_stiffness_per_tyre_N_per_rad"]["fl"]
    assert 10 < c / info["static_wheel_loads_N"]["fl"] < 25


def test_tyre_eval_matches_the_python_api(tmp_path):
    inputs = tmp_path / "in.csv"
    rows = [(4000.0, k, a, 0.0, 0.0, 16.7) for k in (-0.1, 0.0, 0.05) for a in (0.0, 0.05)]
    with inputs.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["Fz", "kappa", "alpha", "gamma", "phit", "Vx"])
        w.writerows(rows)
    out = tmp_path / "out.csv"
    assert main(["tyre", "eval", str(TYRE), "--inputs", str(inputs), "--out", str(out), "--mode", "111"]) == 0
    with out.open() as f:
        table = list(csv.reader(f))
    header = [h.split("[")[0] for h in table[0]]
    assert header[:6] == ["Fx", "Fy", "Fz", "Mx", "My", "Mz"]
    got = np.array(table[1:], dtype=float)
    tyre = MagicFormulaTyre.from_tir(TYRE)
    arr = np.array(rows)
    ref = tyre.evaluate(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3], arr[:, 4], arr[:, 5], use_mode=111)
    assert np.allclose(got[:, 0], ref["Fx"], rtol=1e-12) and np.allclose(got[:, 1], ref["Fy"], rtol=1e-12)


def test_tyre_plot(tmp_path):
    assert main(["tyre", "plot", str(TYRE), "--out", str(tmp_path)]) == 0
    pngs = sorted(tmp_path.glob("*.png"))
    assert len(pngs) >= 3 and all(p.stat().st_size > 10_000 for p in pngs)


def test_tyre_fit_takes_the_output_of_tyre_eval(tmp_path, capsys):
    """eval -> fit on the CSV as eval writes it (units in the header, MFeval's columns): a .tir,
    fit.json, report.md and one PNG per group; the pure lateral group alone on request. The
    fitted file is TYRE's own data refitted from another start (population 8, 4 generations:
    the CLI path, not the accuracy, which tests/test_validate_tyre_fit.py checks)."""
    from vehsim.tyre.fit_data import slip_grid, write_columns_csv

    tyre = MagicFormulaTyre.from_tir(TYRE)
    grid = write_columns_csv(slip_grid(tyre.fnomin, tyre.longvl, loads=(0.6, 1.2)), tmp_path / "grid.csv")
    data = tmp_path / "data.csv"
    assert main(["tyre", "eval", str(TYRE), "--inputs", str(grid), "--out", str(data)]) == 0
    out = tmp_path / "fit.tir"
    assert main(["tyre", "fit", str(data), "--out", str(out), "--start", "pacejka_205_60R15", "--seed", "3",
                 "--generations", "4", "--population", "8", "--report", str(tmp_path / "rep")]) == 0
    text = capsys.readouterr().out
    assert "fx" in text and "% of peak" in text and f"wrote {out}" in text
    report = json.loads((tmp_path / "rep" / "fit.json").read_text())
    assert [g["name"] for g in report["groups"]] == ["fx", "fy", "gxa", "gyk"]
    assert report["options"]["seed"] == 3 and report["start"].endswith("pacejka_205_60R15.tir")
    for g in report["groups"]:
        assert g["rms_pct_of_peak"] <= g["rms_start_pct_of_peak"] and len(g["parameters"]) == len(
            {p["key"] for p in g["parameters"]})
        assert (tmp_path / "rep" / f"fit_{g['name']}.png").stat().st_size > 10_000
    assert "| PKY1 |" in (tmp_path / "rep" / "report.md").read_text()
    fitted = MagicFormulaTyre.from_tir(out)
    assert fitted.fittyp == 6 and fitted.param("PKY1") == pytest.approx(
        next(p["fitted"] for p in report["groups"][1]["parameters"] if p["key"] == "PKY1"), rel=1e-9)
    assert main(["tyre", "fit", str(data), "--out", str(tmp_path / "fy.tir"), "--groups", "fy",
                 "--generations", "2", "--population", "6", "--quiet"]) == 0
    report = json.loads((tmp_path / "fy_report" / "fit.json").read_text())
    assert [g["name"] for g in report["groups"]] == ["fy"]


def test_bench_json(capsys):
    assert main(["bench", "--json", "--duration", "0.5", "--steps", "1000", "--ecu-duration", "1"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("bare_us_per_step", "plant_us_per_step", "step_ratio", "real_time_factor"):
        assert result[key] > 0
    assert result["step_ratio"] == pytest.approx(result["plant_us_per_step"] / result["bare_us_per_step"], rel=1e-2)
    per = result["ecu_us_per_update"]
    assert set(per) == {"naive", "fuzzy", "kalman", "slip", "passthrough"}
    assert all(v["median_us"] > 0 for v in per.values())
    assert result["fuzzy_simpful_to_surface"] > 1.0


def test_info_and_list_describe_plug_ins(capsys):
    """vehsim info --plugin prints options with defaults, units and ranges, inputs, outputs
    and signals; vehsim list names every registered plug-in with its outputs."""
    assert main(["info", "--plugin", "kalman_speed", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    gate = next(o for o in info["options"] if o["name"] == "gate")
    assert (gate["default"], gate["unit"], gate["allowed"]) == (3.0, "-", "[0.5, 100]")
    assert [o["name"] for o in info["outputs"]] == ["vx", "radius_scale"] and info["outputs"][0]["unit"] == "m/s"
    assert any(s["name"] == "innovation" and s["per_wheel"] for s in info["signals"])
    assert main(["info", "--plugin", "wheel_slip"]) == 0
    text = capsys.readouterr().out
    assert "inputs:" in text and "vx" in text and "[m/s]" in text
    assert main(["info", "--plugin", "even_allocation"]) == 0
    assert "takes ChassisDemand -> produces ActuatorCommand" in capsys.readouterr().out
    assert main(["list"]) == 0
    text = capsys.readouterr().out
    for name in ("fuzzy_speed", "kalman_speed", "naive_speed", "wheel_slip", "passthrough",
                 "chassis_demand", "even_allocation", "slip_hold"):
        assert name in text
    assert main(["info", "--plugin", "nope"]) == 2
