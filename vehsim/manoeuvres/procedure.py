"""Shared plumbing of multi-run procedures (ISO 3888-2 speed search, FMVSS 126 series): run
one scenario variant into its own directory, and write a summary as JSON and Markdown.

The procedures themselves (``speed_search.search``, ``fmvss126.run_procedure``) take a
``run`` callable, so their logic is tested without simulating; this module and the runners
that use it (``speed_search.search_entry_speed``, ``fmvss126_runner``) sit above the API.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from vehsim.api import run
from vehsim.output import markdown_rows as markdown_table  # noqa: F401 (the procedures' tables)
from vehsim.scenario import load_scenario


def run_variant(path: str | Path, out: Path | None, overrides: dict):
    """Load scenario ``path`` with dotted ``overrides`` and run it, writing to ``out`` (None:
    in memory). Returns the RunResult."""
    return run(load_scenario(path, overrides), out)


def write_summary(out: Path, summary: dict, markdown: str) -> dict[str, Path]:
    """``summary.json`` (NaN written as null) and ``summary.md`` in ``out``."""
    out.mkdir(parents=True, exist_ok=True)

    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    paths = {"json": out / "summary.json", "md": out / "summary.md"}
    paths["json"].write_text(json.dumps(clean(summary), indent=2) + "\n")
    paths["md"].write_text(markdown)
    return paths
