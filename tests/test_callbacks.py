"""MuJoCo's passive callback is process-global: plants must not interfere, and the callback
that was installed before must come back."""

from __future__ import annotations

import mujoco
import numpy as np

import vehsim
from conftest import SCENARIOS
from vehsim import channels as ch
from vehsim.plant import Plant, attached


def _plant(kph: float, road: str = "dry_asphalt"):
    sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", speed_kph=kph, road=road)
    plant = Plant(sc.vehicle, sc.tyre, sc.road)
    plant.reset(sc.file.initial.state())
    plant.command(np.full(4, 100.0), np.zeros(4), np.array([0.02, 0.02, 0.0, 0.0]))
    return plant


def _alone(kph, road, n):
    plant = _plant(kph, road)
    rec = np.zeros((n, ch.N_TRUTH))
    with attached(plant):
        for k in range(n):
            plant.step(rec)
    return rec


def test_two_plants_interleaved_equal_each_alone():
    """Stepping two different cars alternately in one process gives bit-identical records."""
    n = 500
    ref_a, ref_b = _alone(50.0, "dry_asphalt", n), _alone(80.0, "packed_snow", n)
    a, b = _plant(50.0, "dry_asphalt"), _plant(80.0, "packed_snow")
    rec_a, rec_b = np.zeros_like(ref_a), np.zeros_like(ref_b)
    with attached(a), attached(b):
        for k in range(n):
            a.step(rec_a)
            b.step(rec_b)
    assert np.array_equal(rec_a, ref_a)
    assert np.array_equal(rec_b, ref_b)
    assert not np.array_equal(rec_a, rec_b)


def test_previous_callback_is_restored_and_chained():
    calls = []

    def foreign(model, data):
        calls.append(id(data))

    other_model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><freejoint/>"
                                                 "<geom size='0.1'/></body></worldbody></mujoco>")
    other = mujoco.MjData(other_model)
    plant = _plant(30.0)  # (MjSpec.compile fails while a Python passive callback is installed)
    mujoco.set_mjcb_passive(foreign)
    try:
        with attached(plant):
            rec = np.zeros((3, ch.N_TRUTH))
            plant.step(rec)
            assert id(plant.data) not in calls       # the plant's data went to the plant
            mujoco.mj_step(other_model, other)       # foreign data still reaches the old callback
            assert id(other) in calls
        assert mujoco.get_mjcb_passive() is foreign
    finally:
        mujoco.set_mjcb_passive(None)


def test_callback_cleared_after_run():
    sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", duration=0.05)
    vehsim.run(sc)
    assert mujoco.get_mjcb_passive() is None


def test_compiled_and_python_callbacks_agree(monkeypatch):
    """The compiled callback (cfunc, the default) and the Python dispatcher (used when a foreign
    callback was installed first) run the same kernel: identical records."""
    ref = _alone(70.0, "wet_asphalt", 800)
    monkeypatch.setenv("VEHSIM_PYTHON_CALLBACK", "1")
    assert np.array_equal(_alone(70.0, "wet_asphalt", 800), ref)


def test_extra_forward_passes_advance_nothing():
    """States advance once per step, keyed to the step number: calling mj_forward between
    steps (as a viewer or a user script may) leaves the record bit-identical, for a dynamic
    tyre model with bristle states. (Torque commands only: brake friction and steer targets
    are MuJoCo constraint parameters, read by the next forward pass, so an extra pass applies
    their changes one step earlier; see vehsim.plant.advance_actuators.)"""
    from vehsim.tyre.models import TyreChoice, resolve_tyre_model

    sc = vehsim.load_scenario(SCENARIOS / "straight_coast.toml", speed_kph=40.0)
    recs = []
    for extra in (False, True):
        plant = Plant(sc.vehicle, sc.tyre, sc.road, tyre_model=resolve_tyre_model(TyreChoice(model="lugre")))
        plant.reset(sc.file.initial.state())
        plant.command(np.full(4, 200.0), np.zeros(4), np.zeros(4))
        rec = np.zeros((300, ch.N_TRUTH))
        with attached(plant):
            for _ in range(300):
                plant.step(rec)
                if extra:
                    mujoco.mj_forward(plant.model, plant.data)
                    mujoco.mj_forward(plant.model, plant.data)
        recs.append(rec)
    assert np.array_equal(recs[0], recs[1])


def test_generated_callback_module_is_current():
    """passive_callback.py is generated from STEP_ARRAYS (numba caches a kernel only from a
    file); after a change of STEP_ARRAYS: ``python -c "from vehsim.plant.routing import
    write_callback_module as w; w()"``."""
    from vehsim.plant.routing import CALLBACK_MODULE, callback_source
    assert CALLBACK_MODULE.read_text() == callback_source()


def test_compiled_callback_is_cached_and_finds_the_registry_in_a_new_process(tmp_path):
    """The registry's address reaches the cached callback through a linker symbol: a second
    process loads the callback from the cache (no compilation) and still steps its own plant."""
    import os
    import subprocess
    import sys

    code = ("import numpy as np, vehsim\nfrom vehsim import channels as ch\n"
            "from vehsim.paths import resolve_scenario\nfrom vehsim.plant import Plant, attached\n"
            "from vehsim.plant import passive_callback as pc\n"
            "sc = vehsim.load_scenario(resolve_scenario('straight_coast'), speed_kph=50.0)\n"
            "p = Plant(sc.vehicle, sc.tyre, sc.road); p.reset(sc.file.initial.state())\n"
            "rec = np.zeros((50, ch.N_TRUTH))\n"
            "with attached(p):\n    p.advance(rec, 50)\n"
            "print(pc.passive.cache_hits, rec[-1, ch.TRUTH_INDEX['vx']])")
    env = os.environ | {"NUMBA_CACHE_DIR": str(tmp_path)}
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
            for _ in range(2)]
    (hits0, vx0), (hits1, vx1) = (r.stdout.split() for r in runs)
    assert int(hits1) >= 1 and vx1 == vx0 and 13.0 < float(vx0) < 14.0
