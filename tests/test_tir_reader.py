"""Tests of the .tir reader (vehsim.tyre.tir).

Every error test checks that the ConfigError message names the file, the
field (section/key or line) and the offending value.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from vehsim.errors import ConfigError
from vehsim.tyre import MagicFormulaTyre, read_tir

MODELS = Path(__file__).resolve().parents[1] / "models" / "tyres"
REF = Path(__file__).resolve().parents[2] / "shared" / "reference" / "mfeval"

MINIMAL = """[MDI_HEADER]
FILE_TYPE ='tir'
$ comment line
! another comment
[UNITS]
LENGTH = 'meter'
FORCE = 'newton'
ANGLE = 'radians'
MASS = 'kg'
TIME = 'second'
[MODEL]
FITTYP = 61   $ MF 6.1
LONGVL = 16.7 ! speed
[DIMENSION]
UNLOADED_RADIUS = 0.3
WIDTH = 0.2
[INERTIA]
MASS = 9.5
[VERTICAL]
FNOMIN = 4000
VERTICAL_STIFFNESS = 2.0e5
[LONGITUDINAL_COEFFICIENTS]
PCX1 = 1.6
PDX1 = 1.1
PKX1 = 21.5
[LATERAL_COEFFICIENTS]
PCY1 = 1.2
PDY1 = 1.0
PKY1 = -20.0
[SHAPE]
{radial width}
 1.0 0.0
 0.9 1.0
"""


def _write(tmp_path, text, name="t.tir", newline="\n"):
    p = tmp_path / name
    p.write_bytes(text.replace("\n", newline).encode())
    return p


def _assert_msg(exc, path, field, value):
    msg = str(exc.value)
    assert str(path) in msg, msg
    assert field in msg, msg
    assert str(value) in msg, msg


@pytest.mark.parametrize("newline", ["\n", "\r\n", "\r"])
def test_line_endings(tmp_path, newline):
    t = read_tir(_write(tmp_path, MINIMAL, newline=newline))
    assert t.get("model", "fittyp") == 61.0
    assert t.get("VERTICAL", "VERTICAL_STIFFNESS") == 2.0e5
    assert t.tables["SHAPE"] == [[1.0, 0.0], [0.9, 1.0]]


def test_reference_files_crlf_and_lf_identical(tmp_path):
    """The shared MFeval files are CRLF; an LF copy must give the same parameters."""
    if not REF.is_dir():
        pytest.skip(f"shared reference folder {REF} absent")
    for name in ("MagicFormula52_Parameters", "MagicFormula61_Parameters", "MagicFormula62_Parameters"):
        src = REF / f"{name}.tir"
        assert b"\r\n" in src.read_bytes()
        lf = tmp_path / f"{name}.tir"
        lf.write_bytes(src.read_bytes().replace(b"\r\n", b"\n"))
        assert read_tir(src).sections == read_tir(lf).sections
        assert (MagicFormulaTyre.from_tir(src).p == MagicFormulaTyre.from_tir(lf).p).all()


def test_comments_quotes_case(tmp_path):
    text = MINIMAL.replace("[MODEL]", "[model]").replace("LONGVL = 16.7", "longvl = 16.7") + \
        "[EXTRA]\nNAME = 'a $ not comment ! either'  $ real comment\nOTHER = \"dq\"\nBARE = LEFT\nFD = 1.5D-3\n"
    t = read_tir(_write(tmp_path, text))
    assert t.get("Model", "LongVL") == 16.7
    assert t.get("extra", "name") == "a $ not comment ! either"
    assert t.get("EXTRA", "OTHER") == "dq"
    assert t.get("EXTRA", "BARE") == "LEFT"
    assert t.get("EXTRA", "FD") == pytest.approx(1.5e-3)
    flat = t.flat()
    assert flat["MASS"] == "kg" and flat["MASS1"] == 9.5


@pytest.mark.parametrize("unit", ["'m'", "'METER'", "'metre'", "'meters'"])
def test_si_length_spellings(tmp_path, unit):
    t = read_tir(_write(tmp_path, MINIMAL.replace("LENGTH = 'meter'", f"LENGTH = {unit}")))
    assert t.get("DIMENSION", "UNLOADED_RADIUS") == 0.3


@pytest.mark.parametrize("key,bad", [("LENGTH", "'mm'"), ("FORCE", "'kN'"), ("ANGLE", "'deg'"),
                                     ("TIME", "'ms'"), ("MASS", "'lb'")])
def test_non_si_units_rejected(tmp_path, key, bad):
    old = {"LENGTH": "'meter'", "FORCE": "'newton'", "ANGLE": "'radians'", "TIME": "'second'", "MASS": "'kg'"}[key]
    path = _write(tmp_path, MINIMAL.replace(f"{key} = {old}", f"{key} = {bad}"))
    with pytest.raises(ConfigError) as exc:
        read_tir(path)
    _assert_msg(exc, path, f"[UNITS] {key}", bad.strip("'"))


def test_missing_file(tmp_path):
    path = tmp_path / "nope.tir"
    with pytest.raises(ConfigError) as exc:
        read_tir(path)
    _assert_msg(exc, path, "file", "nope.tir")


def test_malformed_line(tmp_path):
    """A malformed line is named by its number; its text is not echoed (the path may be a
    link to some other file)."""
    path = _write(tmp_path, MINIMAL.replace("WIDTH = 0.2", "WIDTH 0.2"))
    with pytest.raises(ConfigError) as exc:
        read_tir(path)
    _assert_msg(exc, path, "line 16 [DIMENSION]", "9 characters, not shown")
    assert "WIDTH 0.2" not in str(exc.value)


@pytest.mark.parametrize("line,field,value", [
    ("WIDTH = ", "[DIMENSION] WIDTH", "''"),
    ("WIDTH = 'open", "[DIMENSION] WIDTH", "'open"),
    ("WIDTH = 0.2 0.3", "[DIMENSION] WIDTH", "0.2 0.3"),
    ("WI DTH = 0.2", "line 16", "6 characters, not shown"),
])
def test_bad_values(tmp_path, line, field, value):
    path = _write(tmp_path, MINIMAL.replace("WIDTH = 0.2", line))
    with pytest.raises(ConfigError) as exc:
        read_tir(path)
    _assert_msg(exc, path, field, value)


@pytest.mark.parametrize("fittyp", ["7", "60", "'x'", "61.5"])
def test_unknown_fittyp(tmp_path, fittyp):
    path = _write(tmp_path, MINIMAL.replace("FITTYP = 61", f"FITTYP = {fittyp}"))
    with pytest.raises(ConfigError) as exc:
        read_tir(path)
    _assert_msg(exc, path, "FITTYP", fittyp.strip("'"))


def test_missing_fittyp(tmp_path):
    path = _write(tmp_path, MINIMAL.replace("FITTYP = 61   $ MF 6.1\n", ""))
    with pytest.raises(ConfigError) as exc:
        read_tir(path)
    _assert_msg(exc, path, "FITTYP", "None")


def test_line_before_section(tmp_path):
    path = _write(tmp_path, "FITTYP = 61\n" + MINIMAL)
    with pytest.raises(ConfigError) as exc:
        read_tir(path)
    _assert_msg(exc, path, "line 1", "11 characters, not shown")
    assert "FITTYP" not in str(exc.value)


def test_model_level_validation(tmp_path):
    path = _write(tmp_path, MINIMAL.replace("FNOMIN = 4000", "FNOMIN = -4000"))
    with pytest.raises(ConfigError) as exc:
        MagicFormulaTyre.from_tir(path)
    _assert_msg(exc, path, "FNOMIN", "-4000")
    path = _write(tmp_path, MINIMAL.replace("WIDTH = 0.2", "WIDTH = 'wide'"), name="w.tir")
    with pytest.raises(ConfigError) as exc:
        MagicFormulaTyre.from_tir(path)
    _assert_msg(exc, path, "WIDTH", "wide")


def test_use_mode_rejected():
    t = MagicFormulaTyre.from_tir(MODELS / "ev_225_55R17.tir")
    with pytest.raises(ConfigError) as exc:
        t.evaluate(4000, 0, 0, 0, 0, 10, use_mode=131)
    _assert_msg(exc, t.source, "use_mode", "131")


@pytest.mark.parametrize("name,fittyp,version", [("ev_225_55R17", 61, "6.1"), ("suv_235_55R19", 61, "6.1"),
                                                 ("quarter_car_r250", 61, "6.1"),
                                                 ("pacejka_205_60R15", 6, "5.2")])
def test_project_tyres_load(name, fittyp, version):
    path = MODELS / f"{name}.tir"
    text = path.read_text()
    assert "[UNITS]" in text and "LENGTH                   ='meter'" in text
    assert "$ book" in text and "$ assumed" in text   # provenance marks present
    t = MagicFormulaTyre.from_tir(path)
    assert (t.fittyp, t.version) == (fittyp, version)


def test_write_tir_replaces_and_adds_values(tmp_path):
    """vehsim.tyre.tir_write: a copy of the template with values replaced in place (comments
    and the rest kept), keys the template lacks added to their section; it reads back equal."""
    from vehsim.tyre.tir_write import write_tir

    template = tmp_path / "t.tir"
    text = (MODELS / "ev_225_55R17.tir").read_text()
    template.write_text("\n".join(ln for ln in text.splitlines() if not ln.startswith(("PKY7", "RBY4"))) + "\n")
    out = write_tir(template, {"PKY1": -31.25, "PKY7": 0.125, "RBY4": 3.5, "FZMAX": 12345.0}, tmp_path / "o.tir",
                    header="fitted\nby a test")
    lines = out.read_text().splitlines()
    assert lines[:2] == ["$ fitted", "$ by a test"]
    tyre, start = MagicFormulaTyre.from_tir(out), MagicFormulaTyre.from_tir(MODELS / "ev_225_55R17.tir")
    assert (tyre.param("PKY1"), tyre.param("PKY7"), tyre.param("RBY4"), tyre.param("FZMAX")) == (-31.25, 0.125, 3.5, 12345.0)
    assert tyre.param("PCX1") == start.param("PCX1") and tyre.param("VERTICAL_STIFFNESS") == start.param("VERTICAL_STIFFNESS")
    tir = read_tir(out)
    assert tir.get("LATERAL_COEFFICIENTS", "PKY7") == 0.125 and tir.get("VERTICAL_FORCE_RANGE", "FZMAX") == 12345.0
    assert any(ln.startswith("PKY1") and "$" in ln for ln in lines)      # the comment kept
