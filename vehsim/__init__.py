"""vehsim: a MuJoCo-based 14-DOF vehicle simulator for chassis-control research.

``vehsim.run``, ``vehsim.load_scenario`` and ``vehsim.scenario_from_dict`` are the public API
(:mod:`vehsim.api`, :mod:`vehsim.scenario`); they are imported on first use, so that
``import vehsim.ecu_api`` (what the ECU side imports) does not load the plant.
"""

__version__ = "0.1.0"

__all__ = ["__version__", "load_scenario", "run", "scenario_from_dict"]

_LAZY = {"run": "vehsim.api", "load_scenario": "vehsim.scenario", "scenario_from_dict": "vehsim.scenario"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'vehsim' has no attribute {name!r}")
