"""The common config reader: tagged unions, arrays of tables, key aliases, open ranges, infinities."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import pytest

from vehsim.config import MISSING, from_mapping, param
from vehsim.errors import ConfigError


@dataclass(frozen=True, kw_only=True)
class Dot:
    kind: Literal["dot"]
    at: tuple[float, float] = param((0.0, 0.0), unit="m", doc="[x, y]")


@dataclass(frozen=True, kw_only=True)
class Band:
    kind: Literal["band"]
    lo: float = param(unit="m", hi=math.inf, hi_open=True, finite=False)
    hi: float = param(math.inf, unit="m", finite=False)
    level: str | None = param(None, key="class", choices=("A", "B"))

    def validate(self, source, prefix):
        if not self.hi > self.lo:
            raise ConfigError(source, f"{prefix}.hi", self.hi, "must be > lo")


@dataclass(frozen=True, kw_only=True)
class Sheet:
    shapes: tuple[Dot | Band, ...] = param((), single=True)
    corners: tuple[tuple[float, float], ...] = param((), min_items=3, doc="[x, y] points")
    count: int = param(1, lo=0, hi=10)


def _error(data) -> ConfigError:
    with pytest.raises(ConfigError) as e:
        from_mapping(Sheet, data, "s.toml")
    return e.value


def test_tagged_union_picks_the_member_by_kind():
    s = from_mapping(Sheet, {"shapes": [{"kind": "dot", "at": [1, 2]}, {"kind": "band", "lo": -math.inf, "class": "B"}]})
    assert s.shapes == (Dot(kind="dot", at=(1.0, 2.0)), Band(kind="band", lo=-math.inf, level="B"))


def test_a_lone_table_is_an_array_of_one():
    assert from_mapping(Sheet, {"shapes": {"kind": "dot"}}).shapes == (Dot(kind="dot"),)


@pytest.mark.parametrize("data, field, value, allowed", [
    ({"shapes": [{"kind": "disc"}]}, "shapes[0].kind", "disc", "one of dot, band"),
    ({"shapes": [{"at": [0, 0]}]}, "shapes[0].kind", MISSING, "required"),
    ({"shapes": {"kind": "dot", "lo": 1.0}}, "shapes.lo", 1.0, 'unknown key for kind "dot"; allowed: kind, at'),
    ({"shapes": {"kind": "dot", "at": [1.0]}}, "shapes.at", [1.0], "2 values: [x, y]"),
    ({"shapes": [{"kind": "band"}]}, "shapes[0].lo", MISSING, "[-inf, inf) m"),
    ({"shapes": [{"kind": "band", "lo": math.inf}]}, "shapes[0].lo", math.inf, "[-inf, inf) m"),
    ({"shapes": [{"kind": "band", "lo": 0.0, "hi": -math.inf}]}, "shapes[0].hi", -math.inf, "> lo"),
    ({"shapes": [{"kind": "band", "lo": math.nan}]}, "shapes[0].lo", math.nan, "finite"),
    ({"shapes": [{"kind": "band", "lo": 0.0, "class": "C"}]}, "shapes[0].class", "C", "one of A, B"),
    ({"shapes": 3}, "shapes", 3, "a table or an array of tables"),
    ({"corners": [[0, 0], [1, 0]]}, "corners", [[0, 0], [1, 0]], "at least 3 items ([x, y] points)"),
    ({"count": 1.5}, "count", 1.5, "whole number (allowed [0, 10])"),
])
def test_errors_name_field_value_and_allowed(data, field, value, allowed):
    e = _error(data)
    assert e.source == "s.toml" and e.field == field and allowed in e.allowed
    assert e.value is value or e.value == value or (value != value and e.value != e.value)


def test_missing_required_field_says_what_it_takes():
    @dataclass(frozen=True)
    class Outer:
        sheet: Sheet

    with pytest.raises(ConfigError) as e:
        from_mapping(Outer, {}, "o.toml")
    assert str(e.value) == "o.toml: sheet = <missing>: required field is missing; a table with keys shapes, corners, count"
