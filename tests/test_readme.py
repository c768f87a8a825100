"""The README documents the channel contract from its one definition (vehsim/channels.py)."""

from conftest import REPO
from vehsim.channels import markdown_table


def test_readme_channel_table_is_current():
    assert markdown_table() in (REPO / "README.md").read_text()


def test_readme_plugin_example_runs():
    """The controller example of the README drives a real run and damps the yaw response."""
    import re
    import sys
    import types

    import vehsim
    from conftest import SCENARIOS

    text = (REPO / "README.md").read_text()
    code = re.search(r"```python\n(import numpy as np\nfrom dataclasses import dataclass\nfrom vehsim.ecu_api import.*?)```",
                     text, re.S).group(1)
    module = types.ModuleType("readme_example")
    exec(code, module.__dict__)
    sys.modules["readme_example"] = module
    try:
        runs = {}
        for name in ("passthrough", "readme_example:YawDamper"):
            sc = vehsim.load_scenario(SCENARIOS / "step_steer.toml", duration=3.0,
                                      **{"controller.name": name, "output.rrd": False})
            runs[name] = vehsim.run(sc)
        plain, damped = (runs[n]["yaw_rate"][-500:].mean() for n in runs)
        assert 0.3 * plain < damped < 0.95 * plain
    finally:
        del sys.modules["readme_example"]
