"""Monte Carlo sampling of scenario fields for ``vehsim sweep --sample``.

A sampled field is ``KEY=KIND:ARGS`` on any dotted scenario key (``vehicle_set.mass.total``,
``seed``, ``ecu.mass_scale``, ``road.friction.base``, a plug-in option ...):

    uniform:LO:HI      a float uniform in [LO, HI)
    normal:MEAN:SD     a float from N(MEAN, SD^2)
    integer:LO:HI      an integer uniform in [LO, HI] (sensor and plug-in seeds)
    choice:A,B,C       one of the values, equally likely (values as TOML reads them)

Draws are reproducible and independent per field: field ``key`` takes its values from its own
generator, seeded by the sweep's seed and the key's CRC-32, so adding a field to a study does
not change the draws of the others, and sample i is the same whichever ``--jobs``. A sample
the scenario rejects (a mass below the sprung mass, a friction below 0) is a failed sample,
counted and kept with its cause; only a malformed distribution is a usage error.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from vehsim.errors import ConfigError

KINDS = ("uniform", "normal", "integer", "choice")
MAX_SAMPLES = 100000


@dataclass(frozen=True)
class Distribution:
    """One sampled field: ``kind`` (:data:`KINDS`) and its parameters (numbers, or the
    choices)."""

    key: str
    kind: str
    params: tuple

    def draw(self, n: int, seed: int) -> list[Any]:
        """``n`` values of this field for the sweep's ``seed`` (module notes)."""
        rng = np.random.default_rng([seed, zlib.crc32(self.key.encode())])
        if self.kind == "uniform":
            return [float(v) for v in rng.uniform(self.params[0], self.params[1], n)]
        if self.kind == "normal":
            return [float(v) for v in rng.normal(self.params[0], self.params[1], n)]
        if self.kind == "integer":
            return [int(v) for v in rng.integers(self.params[0], self.params[1], n, endpoint=True)]
        return [self.params[int(i)] for i in rng.integers(0, len(self.params), n)]


def parse_sample(item: str, parse_value: Callable[[str], Any]) -> Distribution:
    """``"a.b=uniform:0.3:1.0"`` -> Distribution; a ConfigError naming the flag, the field and
    what is allowed."""
    if "=" not in item:
        raise ConfigError("--sample", item, item, "expected KEY=KIND:ARGS, KIND one of " + ", ".join(KINDS))
    key, spec = (s.strip() for s in item.split("=", 1))
    kind, _, args = spec.partition(":")
    where = f"{key}"
    if not key or kind not in KINDS:
        raise ConfigError("--sample", where, spec, "KIND one of " + ", ".join(KINDS))
    if kind == "choice":
        values = tuple(parse_value(v.strip()) for v in args.split(",") if v.strip())
        if not values:
            raise ConfigError("--sample", where, spec, "choice:A,B,... needs at least one value")
        return Distribution(key, kind, values)
    parts = args.split(":")
    try:
        numbers = tuple(float(p) for p in parts)
    except ValueError:
        numbers = ()
    if len(numbers) != 2 or not all(math.isfinite(x) for x in numbers):
        raise ConfigError("--sample", where, spec, f"{kind}:A:B with two finite numbers")
    a, b = numbers
    if kind in ("uniform", "integer") and not a <= b:
        raise ConfigError("--sample", where, spec, f"{kind}:LO:HI needs LO <= HI")
    if kind == "normal" and b < 0.0:
        raise ConfigError("--sample", where, spec, "normal:MEAN:SD needs SD >= 0")
    if kind == "integer":
        if a != int(a) or b != int(b):
            raise ConfigError("--sample", where, spec, "integer:LO:HI needs whole numbers")
        return Distribution(key, kind, (int(a), int(b)))
    return Distribution(key, kind, numbers)


def draw_points(distributions: list[Distribution], n: int, seed: int) -> list[dict[str, Any]]:
    """``n`` sample points {key: value} of the ``distributions`` for ``seed``."""
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_SAMPLES:
        raise ConfigError("vehsim sweep", "--samples", n, f"allowed [1, {MAX_SAMPLES}] with --sample")
    keys = [d.key for d in distributions]
    if len(set(keys)) != len(keys):
        raise ConfigError("vehsim sweep", "--sample", keys, "each key at most once")
    columns = {d.key: d.draw(n, seed) for d in distributions}
    return [{k: columns[k][i] for k in keys} for i in range(n)]


def distribution_stats(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per numeric metric column of the ok rows: count, mean, sd, min, p5, p50, p95, max."""
    ok = [r for r in rows if r.get("status") == "ok"]
    columns: list[str] = []
    for r in ok:
        columns += [k for k, v in r.items() if k not in columns and "[" in k and _is_number(v)]
    out = []
    for c in columns:
        x = np.array([r[c] for r in ok if _is_number(r.get(c)) and math.isfinite(r[c])], float)
        if not x.size:
            continue
        p5, p50, p95 = np.percentile(x, [5, 50, 95])
        out.append({"metric": c, "n": int(x.size), "mean": float(x.mean()),
                    "sd": float(x.std(ddof=1)) if x.size > 1 else 0.0, "min": float(x.min()),
                    "p5": float(p5), "p50": float(p50), "p95": float(p95), "max": float(x.max())})
    return out


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)
