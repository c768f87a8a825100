"""Fuzz test of the input path: every bundled scenario, vehicle, road and ``.tir`` file,
mutated (a key deleted or given twice, a value set to 0 / negative / huge / NaN / inf / a
string / an array / a table, a table made a value, an unknown key, the file truncated,
bytes that are not UTF-8 or not text inserted), then run through the CLI in-process.

Every mutation must end in one of two ways: exit 2 with a message ``vehsim: error: FILE:
FIELD = VALUE: ALLOWED`` that names the mutated file or the scenario, or a run that
completes (exit 0, or 1 for a run that failed and wrote its metrics). Any other exception,
or a case that takes longer than CASE_TIMEOUT, fails the test with the mutation printed
(seed, file, case number, what was changed) so it can be reproduced with ``_mutations``.

Bounded: a fixed seed, a fixed number of mutations per file, runs shortened to 0.2 s
without Parquet or Rerun output (about 40 s on one core; the plug-in registry and the
package versions, looked up from the installed metadata on every run, are cached here).
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import random
import re
import shutil
import signal
import time
from pathlib import Path
from typing import NamedTuple

import pytest
from conftest import REPO, SCENARIOS

SEED = 20261217
PER_FILE = {"scenario": 8, "vehicle": 24, "road": 10, "tyre": 24}
CASE_TIMEOUT = 60          # s: a case slower than this is a hang
DURATION = "0.2"           # s of every run that validates
HOST = SCENARIOS / "step_steer.toml"   # the scenario that runs a mutated vehicle, road or tyre

VALUES = ("0", "-1", "-1e300", "1e300", "1e-300", "nan", "inf", "-inf", '"x"', "[]", "[1, 2]", "{}",
          "true", '"' + "y" * 240 + '"')   # longer than a message shows, shorter than NAME_MAX
TIR_VALUES = ("0", "-1", "1e30", "-1e30", "1e-300", "nan", "'x'", "", "1 2")
_TOML_KEY = re.compile(rb"^\s*[A-Za-z0-9_\"'.-]+\s*=")
_TOML_HEADER = re.compile(rb"^\s*\[\[?\s*([A-Za-z0-9_.]+)\s*\]\]?\s*$")
_TIR_KEY = re.compile(rb"^\s*[A-Za-z_][A-Za-z0-9_]*\s*=")


def _files() -> list[tuple[str, Path]]:
    models = REPO / "models"
    return ([("scenario", p) for p in sorted(SCENARIOS.glob("*.toml"))]
            + [("vehicle", p) for p in sorted((models / "vehicles").glob("*.toml"))]
            + [("road", p) for p in sorted((models / "roads").glob("*.toml"))]
            + [("tyre", p) for p in sorted((models / "tyres").glob("*.tir"))])


class Mutation(NamedTuple):
    what: str          # for the failure message: the operation, the line, the old and new text
    data: bytes
    top_key: str       # the top-level TOML key of the line changed ("" if none)


def _mutate(raw: bytes, rng: random.Random, tir: bool) -> Mutation:
    """One mutation of a file's bytes."""
    lines = raw.split(b"\n")
    keyed = [i for i, line in enumerate(lines) if (_TIR_KEY if tir else _TOML_KEY).match(line)]
    headers = [i for i, line in enumerate(lines) if not tir and _TOML_HEADER.match(line)]
    ops = ["value"] * 6 + ["delete", "delete", "duplicate", "unknown", "truncate", "bytes"]
    ops += ["table"] if headers else []
    op = rng.choice(ops)
    i = rng.choice(keyed) if keyed else 0
    line = lines[i] if lines else b""
    top = "" if tir or any(h < i for h in headers) else line.split(b"=", 1)[0].strip().decode()
    if op == "value" and keyed:
        value = rng.choice(TIR_VALUES if tir else VALUES).encode()
        lines[i] = line.split(b"=", 1)[0] + b"= " + value
        return Mutation(f"line {i + 1}: {line[:80]!r} -> value {value[:20]!r}", b"\n".join(lines), top)
    if op == "delete" and keyed:
        del lines[i]
        return Mutation(f"line {i + 1} deleted: {line[:80]!r}", b"\n".join(lines), top)
    if op == "duplicate" and keyed:
        lines.insert(i + 1, line)
        return Mutation(f"line {i + 1} given twice: {line[:80]!r}", b"\n".join(lines), top)
    if op == "unknown":
        lines.insert(i + 1, b"BOGUS_KEY = 1" if tir else b"bogus_key = 1")
        return Mutation(f"unknown key after line {i + 1}", b"\n".join(lines), "")
    if op == "table":
        j = rng.choice(headers)
        name = _TOML_HEADER.match(lines[j]).group(1)
        lines[j] = name + b" = 3"
        return Mutation(f"line {j + 1}: table {name!r} made a number", b"\n".join(lines), "")
    if op == "bytes":
        pos = rng.randrange(len(raw) + 1)
        junk = rng.choice([b"\xff\xfe", b"\xc3(", b"\x00\x01\x02", bytes(rng.randrange(256) for _ in range(8))])
        return Mutation(f"bytes {junk!r} at offset {pos}", raw[:pos] + junk + raw[pos:], "")
    cut = rng.randrange(len(raw) + 1)
    return Mutation(f"truncated at byte {cut} of {len(raw)}", raw[:cut], "")


def _mutations(kind: str, path: Path, n: int) -> list[Mutation]:
    """The ``n`` mutations of ``path`` this test runs (reproducible: seeded per file)."""
    rng = random.Random(f"{SEED}:{path.name}")
    raw = path.read_bytes()
    return [_mutate(raw, rng, kind == "tyre") for _ in range(n)]


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang(f"no result within {CASE_TIMEOUT} s")


def _case_files(kind: str, path: Path, data: bytes, work: Path) -> tuple[Path, Path]:
    """(scenario to run, the mutated file) for one mutation of ``path``."""
    if kind == "scenario":
        target = work / "scenarios" / path.name     # beside a copy of stacks/ (relative paths)
        target.write_bytes(data)
        return target, target
    target = work / f"mutated_{path.name}"
    target.write_bytes(data)
    host = HOST.read_text()
    if kind == "vehicle":
        host = host.replace('vehicle = "seed000_ev"', f'vehicle = "{target}"')
    elif kind == "road":
        host = host.replace('road = "dry_asphalt"', f'road = "{target}"')
    else:
        host = host.replace("seed = 1\n", f'seed = 1\ntyre = "{target}"\n')
    scenario = work / "host.toml"
    scenario.write_text(host)
    return scenario, target


def _run_case(scenario: Path, out: Path, shorten: bool = True) -> tuple[int, str]:
    """(exit code, stderr) of ``vehsim run`` in-process; ``shorten``: --duration DURATION
    (not when the mutation is of the duration itself, which no mutation leaves valid)."""
    from vehsim.cli import main

    err = io.StringIO()
    argv = ["run", str(scenario), "--out", str(out), "--quiet", "--set", "output.rrd=false",
            "--set", "output.parquet=false", *(("--duration", DURATION) if shorten else ())]
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:    # argparse
            code = exc.code
    return code, err.getvalue()


def _judge(code, err: str, out: Path, names: tuple[str, ...]) -> str | None:
    """None if the outcome is one of the two allowed, else what is wrong."""
    if code == 2:
        last = err.strip().splitlines()[-1] if err.strip() else ""
        m = re.match(r"vehsim: error: (.+?): (\S.*?) = (.+?): (.+)$", last)
        if m is None:
            return f"exit 2 without a 'FILE: FIELD = VALUE: ALLOWED' message: {last[:300]!r}"
        if not any(n in m.group(1) for n in names):
            return f"the message names {m.group(1)!r}, not the mutated file or the scenario"
        if len(last) > 3000:
            return f"a message of {len(last)} characters"
        return None
    if code in (0, 1):
        metrics = out / "metrics.json"
        if not metrics.is_file():
            return f"exit {code} without metrics.json"
        if code == 1 and json.loads(metrics.read_text()).get("status") == "ok":
            return "exit 1 for a run whose status is ok"
        return None
    return f"exit code {code!r}"


@pytest.fixture(scope="module")
def fast_cli(tmp_path_factory):
    """Cache the installed-metadata look-ups each run repeats (0.2 s of a 0.3 s run), and run
    the host scenario once as it is (it must complete; the plant's kernels are compiled then,
    not inside a timed case)."""
    import vehsim.api
    import vehsim.plugins

    saved = vehsim.plugins.entry_points, vehsim.api.package_versions
    cached = functools.lru_cache(maxsize=None)(lambda group: tuple(saved[0](group=group)))
    vehsim.plugins.entry_points = lambda group: cached(group)
    vehsim.api.package_versions = functools.lru_cache(maxsize=None)(saved[1])
    out = tmp_path_factory.mktemp("host") / "out"
    code, err = _run_case(HOST, out)
    assert code == 0 and _judge(code, err, out, ()) is None, err
    yield
    vehsim.plugins.entry_points, vehsim.api.package_versions = saved


@pytest.mark.parametrize("kind", list(PER_FILE))
def test_fuzz_bundled_files(kind, tmp_path, fast_cli):
    shutil.copytree(SCENARIOS / "stacks", tmp_path / "scenarios" / "stacks")
    failures, outcomes, start = [], {"exit 2": 0, "ran": 0}, time.monotonic()
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        for path in (p for k, p in _files() if k == kind):
            for n, (what, data, top_key) in enumerate(_mutations(kind, path, PER_FILE[kind])):
                scenario, target = _case_files(kind, path, data, tmp_path)
                out = tmp_path / "out" / f"{path.stem}_{n}"
                tag = f"seed {SEED}, {kind} {path.name} mutation {n}: {what}"
                shorten = not (kind == "scenario" and top_key == "duration")
                code = None
                signal.alarm(CASE_TIMEOUT)
                try:
                    code, err = _run_case(scenario, out, shorten)
                    problem = _judge(code, err, out, (str(target), str(scenario)))
                except Exception as exc:  # noqa: BLE001 (a traceback in the CLI, or a hang)
                    problem = f"{type(exc).__name__}: {str(exc)[:300]}"
                finally:
                    signal.alarm(0)
                outcomes["exit 2" if problem is None and code == 2 else "ran"] += problem is None
                if problem:
                    failures.append(f"{tag}\n    -> {problem}")
    finally:
        signal.signal(signal.SIGALRM, old)
    wall = time.monotonic() - start
    print(f"{kind}: {outcomes} in {wall:.1f} s")
    assert not failures, f"{len(failures)} bad outcomes:\n" + "\n".join(failures)
