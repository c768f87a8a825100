"""Write a ``.tir`` file as a copy of another with some values replaced.

The copy keeps the template's sections, comments and layout, so a fitted file reads like the
file it started from; a key the template lacks is added at the end of the section its
coefficient family lives in (PCX*, RBX* -> [LONGITUDINAL_COEFFICIENTS], PCY*, RBY* ->
[LATERAL_COEFFICIENTS], ranges -> their [*_RANGE] section). The result is read back with
:meth:`MagicFormulaTyre.from_tir`, so it passes :mod:`vehsim.tyre.mf_limits`.
"""

from __future__ import annotations

import re
from pathlib import Path

_LINE = re.compile(r"^(\s*)([A-Za-z_][A-Za-z0-9_]*)(\s*=\s*)([^$!]*?)(\s*[$!].*)?$")
_SECTION = re.compile(r"^\s*\[\s*([A-Za-z0-9_ ]+?)\s*\]")
_RANGE_SECTION = {"FZMIN": "VERTICAL_FORCE_RANGE", "FZMAX": "VERTICAL_FORCE_RANGE",
                  "KPUMIN": "LONG_SLIP_RANGE", "KPUMAX": "LONG_SLIP_RANGE",
                  "ALPMIN": "SLIP_ANGLE_RANGE", "ALPMAX": "SLIP_ANGLE_RANGE",
                  "CAMMIN": "INCLINATION_ANGLE_RANGE", "CAMMAX": "INCLINATION_ANGLE_RANGE"}


def _section_of(key: str) -> str:
    if key in _RANGE_SECTION:
        return _RANGE_SECTION[key]
    return "LONGITUDINAL_COEFFICIENTS" if key[2] == "X" else "LATERAL_COEFFICIENTS"


def _format(value: float) -> str:
    return f"{value:.10g}"


def write_tir(template, values: dict[str, float], out, header: str = "") -> Path:
    """Copy the ``.tir`` file ``template`` to ``out`` with ``values`` ({KEY: number})
    replaced or added; ``header``: comment lines put first (each prefixed with ``$``)."""
    lines = Path(template).read_text(encoding="utf-8", errors="replace").splitlines()
    todo = {k.upper(): float(v) for k, v in values.items()}
    section = None
    out_lines: list[str] = [f"$ {h}" for h in header.splitlines()]
    ends: dict[str, int] = {}           # section -> index after its last line in out_lines
    for line in lines:
        m = _SECTION.match(line)
        if m:
            section = m.group(1).strip().upper().replace(" ", "_")
            out_lines.append(line)
            ends[section] = len(out_lines)
            continue
        m = _LINE.match(line)
        if m and section not in ("UNITS", "MDI_HEADER") and m.group(2).upper() in todo:
            key = m.group(2).upper()
            text = _format(todo.pop(key))
            width = max(len(m.group(4)), len(text))
            line = f"{m.group(1)}{m.group(2)}{m.group(3)}{text:<{width}}{m.group(5) or ''}"
        out_lines.append(line)
        if section is not None and line.strip() and not line.lstrip().startswith(("$", "!")):
            ends[section] = len(out_lines)
    # keys the template lacks: into their section (created at the end if it is missing)
    for key, value in todo.items():
        sec = _section_of(key)
        new = f"{key:<25}= {_format(value):<16}$ added by vehsim tyre fit"
        if sec not in ends:
            out_lines += [f"[{sec}]"]
            ends[sec] = len(out_lines)
        at = ends[sec]
        out_lines.insert(at, new)
        for s, e in ends.items():
            if e >= at:
                ends[s] = e + 1
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(out_lines) + "\n", encoding="utf-8")
    return out
