"""Damaged and edited case files either load (and then round-trip) or fail with a one-line
CaseError naming the file and, for a bad value, the field: never another exception.

The files are the written default case (and variants with sensors, a trapezoid, and an old
file with absolute clamp and sensor points) after random text edits (values of random type
and size, deleted/duplicated lines, renamed keys, inserted junk) and byte-level damage
(flipped/inserted/deleted bytes, truncation, invalid UTF-8).
"""

from __future__ import annotations

import dataclasses
import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aeroplate import Case, CaseError
from aeroplate.case import Geometry

_SENSORS = dataclasses.replace(Case.default(), geometry=Geometry(
    sensors={"mid": (0.3, 0.1), "root te": (0.381, 0.0)}))
_TRAPEZOID = dataclasses.replace(Case.default(), geometry=Geometry(
    planform="trapezoid", leading_edge_sweep_deg=30.0, semi_span=0.4, clamp_start_c=0.0,
    clamp_end_c=0.5))
_OLD = ("# an old case file: absolute clamp and sensor points\n[geometry]\nroot_chord = 0.381\n"
        "thickness = 0.0023812499999999997\nclamp_start = 0.0762\nclamp_end = 0.3048\n"
        "[geometry.sensors]\nmid = [0.3, 0.1]\ntip = [0.381, 0.381]\n[modes]\nn_bending = 8\n")
BASES = [Case.default().to_toml(), _SENSORS.to_toml(), _TRAPEZOID.to_toml(), _OLD]

# a field "section.key", or a table "[name]" (an unknown or misplaced section)
_FIELD = re.compile(r"\b(model|geometry|material|fe|modes|damping|air|lattice|rom)\.\S|\[[^\]]+\]")
_FILE_LEVEL = ("not valid TOML", "not UTF-8", "cannot read case file", "not a readable TOML")

# -- text edits -----------------------------------------------------------------------------

_toml_values = st.one_of(
    st.integers(), st.integers(min_value=-10**500, max_value=10**500),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(min_value=-1e6, max_value=1e6).map(repr),
    st.sampled_from(["true", "false", "nan", "-inf", "1e999", "0x1F", "0o17", "1_000",
                     "1979-05-27T07:32:00Z", "[]", "[1, 2]", "[[1], [2]]", "{}",
                     "{x_c = 0.5, y_b = 0.25}", "{x_c = 2, y_b = 0}", "[0.3, 0.1]",
                     '"calibrate"', '"delta"', '"trapezoid"', '"full"', '"morley"', '""']),
    st.text(max_size=20).map(lambda s: '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'),
    st.text(max_size=20),
).map(str)


def _lines(text: str) -> list[str]:
    return text.split("\n")


@st.composite
def _text_edit(draw, text: str) -> str:
    lines = _lines(text)
    i = draw(st.integers(0, len(lines) - 1))
    kind = draw(st.sampled_from(["value", "delete", "duplicate", "rename", "junk", "swap"]))
    line = lines[i]
    if kind == "value" and "=" in line:
        key = line.split("=", 1)[0]
        lines[i] = f"{key}= {draw(_toml_values)}"
    elif kind == "delete":
        del lines[i]
    elif kind == "duplicate":
        lines.insert(i, line)
    elif kind == "rename" and "=" in line:
        key, rest = line.split("=", 1)
        new = draw(st.one_of(
            st.sampled_from(["root_chord", "clamp_start", "clamp_end", "semi_span", "x_c",
                             "sensors", "thicknes", "mesh_level", "tip"]),
            st.text(alphabet="abcdefghijklmnopqrstuvwxyz_.-\"' 0123456789", min_size=0,
                    max_size=12)))
        lines[i] = f"{new} ={rest}"
    elif kind == "swap":
        j = draw(st.integers(0, len(lines) - 1))
        lines[i], lines[j] = lines[j], lines[i]
    else:
        lines.insert(i, draw(st.text(max_size=30)))
    return "\n".join(lines)


@st.composite
def _byte_edit(draw, data: bytes) -> bytes:
    kind = draw(st.sampled_from(["flip", "insert", "delete", "truncate", "invalid_utf8"]))
    n = len(data)
    i = draw(st.integers(0, max(n - 1, 0)))
    if kind == "flip" and n:
        bit = 1 << draw(st.integers(0, 7))
        return data[:i] + bytes([data[i] ^ bit]) + data[i + 1:]
    if kind == "insert":
        return data[:i] + draw(st.binary(min_size=1, max_size=8)) + data[i:]
    if kind == "delete":
        return data[:i] + data[i + draw(st.integers(1, 16)):]
    if kind == "truncate":
        return data[:i]
    return data[:i] + draw(st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x80\x80",
                                            b"\xf8\x88\x80\x80\x80"])) + data[i:]


@st.composite
def damaged_case_files(draw) -> bytes:
    text = draw(st.sampled_from(BASES))
    for _ in range(draw(st.integers(0, 4))):
        text = draw(_text_edit(text))
    data = text.encode("utf-8", errors="surrogatepass")
    for _ in range(draw(st.integers(0, 3))):
        data = draw(_byte_edit(data))
    return data


def _check(path, data: bytes) -> None:
    path.write_bytes(data)
    try:
        case = Case.from_toml(path)
    except CaseError as err:
        message = str(err)
        assert "\n" not in message, message
        assert str(path) in message, message
        if not any(m in message for m in _FILE_LEVEL):
            assert _FIELD.search(message), message
        return
    again = Case.from_toml_string(case.to_toml())
    assert again == case and hash(again) == hash(case)


@pytest.fixture(scope="module")
def case_path(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz") / "case.toml"


_FAST = settings(max_examples=100, deadline=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@_FAST
@given(data=damaged_case_files())
def test_damaged_case_files_load_or_fail_cleanly(case_path, data):
    _check(case_path, data)


@pytest.mark.slow
@settings(max_examples=1000, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=damaged_case_files())
def test_damaged_case_files_load_or_fail_cleanly_many(case_path, data):
    _check(case_path, data)


@pytest.mark.parametrize("text", [
    "[geometry]\nroot_chord = 0.5\n",          # a plain edit loads
    "[geometry.sensors]\n\"a\\nb\" = {x_c = 0.9, y_b = 0.1}\n",   # odd sensor names round-trip
    "[geometry.sensors]\n\"\" = {x_c = 0.9, y_b = 0.1}\n",
    "[geometry]\nclamp_start = 0\nclamp_end = 0.381\n",
])
def test_edge_files_round_trip(case_path, text):
    _check(case_path, text.encode())
    Case.from_toml(case_path)  # and they do load
