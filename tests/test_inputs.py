"""Input checks made before any model is built: bad values name the option, the value and
what was expected; good values come back cleaned."""

from __future__ import annotations

import doctest
import os

import numpy as np
import pytest

from aeroplate import inputs as v
from aeroplate.errors import CaseError


def _refused(call, *words):
    with pytest.raises(CaseError) as err:
        call()
    message = str(err.value)
    assert "\n" not in message
    for w in words:
        assert w in message, message
    return message


def test_module_examples():
    res = doctest.testmod(v)
    assert res.failed == 0 and res.attempted > 0


@pytest.mark.parametrize("value, words", [
    (float("nan"), ["--speed", "nan", "(0, 100] m/s"]),
    (float("inf"), ["--speed", "inf", "100"]),
    (0.0, ["--speed", "0.0", "(0, 100]"]),
    (-5.0, ["--speed", "-5.0"]),
    (150.0, ["--speed", "150.0", "100"]),
    ("fast", ["--speed", "'fast'", "airspeed"]),
    (True, ["--speed", "True"]),
    (None, ["--speed", "None"]),
])
def test_speed_refused(value, words):
    _refused(lambda: v.speed(value, "--speed"), *words)


def test_speed_accepted_and_bound_adjustable():
    assert v.speed(20) == 20.0 and isinstance(v.speed(np.float32(20)), float)
    assert v.speed(100.0) == 100.0
    assert v.speed(150.0, maximum=200.0) == 150.0
    _refused(lambda: v.speed(0.0), "speed", "0.0")  # default name


@pytest.mark.parametrize("call, words", [
    (lambda: v.alpha0_deg(12.0, "--alpha0-deg"), ["--alpha0-deg", "12.0", "[-10, 10] deg"]),
    (lambda: v.alpha0_deg(float("nan")), ["alpha0_deg", "nan"]),
    (lambda: v.alpha0_deg(-10.5), ["alpha0_deg", "-10.5"]),
    (lambda: v.duration(0.0, "--duration"), ["--duration", "0.0", "(0, 600] s"]),
    (lambda: v.duration(1e9, "--duration"), ["--duration", "1000000000.0", "600"]),
    (lambda: v.duration(float("inf")), ["duration", "inf"]),
    (lambda: v.frequency_hz(-1.0, "--frequency"), ["--frequency", "-1.0", "[0, 1000] Hz"]),
    (lambda: v.frequency_hz(float("nan"), "--frequency"), ["--frequency", "nan"]),
    (lambda: v.frequency_hz(5e3, "f"), ["f ", "5000.0", "1000"]),
    (lambda: v.amplitude_deg(45.0, "--amplitude-deg"), ["--amplitude-deg", "45.0", "[-10, 10]"]),
    (lambda: v.amplitude_deg(float("-inf"), "a"), ["a must", "-inf"]),
])
def test_scalar_checks_refused(call, words):
    _refused(call, *words)


def test_scalar_checks_accepted():
    assert v.alpha0_deg(-2) == -2.0 and v.alpha0_deg(10.0) == 10.0
    assert v.duration(4) == 4.0
    assert v.frequency_hz(0) == 0.0 and v.frequency_hz(40.0) == 40.0
    assert v.amplitude_deg(-0.75) == -0.75


@pytest.mark.parametrize("text, words", [
    ("", ["--alpha0-deg", "comma-separated", "empty", "''"]),
    (" , ", ["--alpha0-deg", "empty"]),
    ("0,,1", ["--alpha0-deg", "got '' in '0,,1'"]),
    ("0,nan", ["--alpha0-deg", "'nan'", "finite"]),
    ("inf", ["--alpha0-deg", "'inf'"]),
    ("1,two", ["--alpha0-deg", "'two'"]),
    ("1,2,", ["--alpha0-deg", "''"]),
])
def test_parse_list_refused(text, words):
    _refused(lambda: v.parse_list(text, "--alpha0-deg"), *words)


def test_parse_list_accepted_and_checked_per_item():
    assert v.parse_list(" 0, 0.5 ,1e0", "--alpha0-deg") == [0.0, 0.5, 1.0]
    _refused(lambda: v.parse_list("0,20", "--alpha0-deg", each=v.alpha0_deg),
             "--alpha0-deg", "20.0", "[-10, 10]")
    _refused(lambda: v.parse_list(None, "--x"), "--x", "None")


@pytest.mark.parametrize("text, words", [
    ("nan:45:1", ["--speeds must be start:stop:step with 0 < start <= stop and step > 0",
                  "got 'nan:45:1'"]),
    ("5:inf:1", ["--speeds", "'5:inf:1'"]),
    ("45:5:1", ["--speeds", "start <= stop", "'45:5:1'"]),
    ("5:45:0", ["--speeds", "step > 0", "'5:45:0'"]),
    ("5:45:-1", ["--speeds", "'5:45:-1'"]),
    ("0:45:1", ["--speeds", "0 < start", "'0:45:1'"]),
    ("5:45", ["--speeds", "start:stop:step", "'5:45'"]),
    ("5:45:1:2", ["--speeds", "'5:45:1:2'"]),
    ("a:b:c", ["--speeds", "'a:b:c'"]),
    ("1:1e9:1", ["--speeds", "at most 100000 points", "'1:1e9:1'"]),
    ("1:2:1e-300", ["--speeds", "at most 100000 points"]),
    (5, ["--speeds", "5"]),
])
def test_parse_range_refused(text, words):
    _refused(lambda: v.parse_range(text, "--speeds", positive=True), *words)


def test_parse_range_checks_its_ends():
    _refused(lambda: v.parse_range("5:150:5", "--speeds", positive=True, each=v.speed),
             "--speeds", "150.0", "(0, 100] m/s")
    assert v.parse_range("5:45:0.5", "--speeds", positive=True, each=v.speed).size == 81


def test_parse_range_gives_the_points_as_written():
    # start + k step in floating point gives 0.30000000000000004 at k = 3; a point of a
    # sweep axis must be selectable by the value written (ds.sel(alpha0_deg=0.3))
    assert v.parse_range("0:1:0.1", "x").tolist() == [k / 10 for k in range(11)]
    assert v.parse_range("0.05:0.3:0.05", "x").tolist() == [0.05, 0.1, 0.15, 0.2, 0.25, 0.3]
    assert v.parse_range("1e-3:3e-3:1e-3", "x").tolist() == [0.001, 0.002, 0.003]
    assert v.parse_range("5:45:0.5", "x").tolist() == [5 + k / 2 for k in range(81)]
    # exact where the arithmetic was exact, and never worse than it
    assert v.parse_range("1e15:1.000000000001e15:0.5", "x").tolist()[:2] == [1e15, 1e15 + 0.5]
    assert v.parse_range("1.7e308:1.7e308:1e-12", "x").tolist() == [1.7e308]
    assert str(v.parse_range("-0.9:0:0.3", "x")[-1]) == "0.0"  # not -0.0


def test_parse_range_points():
    np.testing.assert_array_equal(v.parse_range("5:7:0.5", "--speeds", positive=True),
                                  [5.0, 5.5, 6.0, 6.5, 7.0])
    # stop off the grid is not reached; stop on the grid despite rounding is included
    np.testing.assert_array_equal(v.parse_range("0:1:0.4", "r"), [0.0, 0.4, 0.8])
    assert v.parse_range("0:0.3:0.1", "r").size == 4
    np.testing.assert_array_equal(v.parse_range("-2:2:2", "--alpha0-deg"), [-2.0, 0.0, 2.0])
    np.testing.assert_array_equal(v.parse_range("3:3:1", "r"), [3.0])
    assert v.parse_range("1:100000:1", "r").size == 100_000


def test_output_file(tmp_path):
    target = tmp_path / "out.json"
    assert v.output_file(target, "--write") == target
    assert v.output_file(str(target), "--write") == target
    assert not target.exists()  # nothing created
    target.write_text("{}")
    assert v.output_file(target, "--write") == target  # overwriting is allowed
    _refused(lambda: v.output_file(tmp_path, "--write"), "--write", "not a directory",
             str(tmp_path))
    _refused(lambda: v.output_file(str(tmp_path / "sub") + "/", "--write"), "--write",
             "file path")
    _refused(lambda: v.output_file(tmp_path / "absent" / "out.json", "--write"), "--write",
             "existing directory", str(tmp_path / "absent"))
    _refused(lambda: v.output_file(target / "x.png", "--plot"), "--plot", "not one",
             str(target))
    _refused(lambda: v.output_file("", "--write"), "--write", "''")


def test_output_dir(tmp_path):
    assert v.output_dir(tmp_path, "--out") == tmp_path
    new = tmp_path / "a" / "b"
    assert v.output_dir(new, "--out") == new
    assert not (tmp_path / "a").exists()  # nothing created
    f = tmp_path / "file"
    f.write_text("")
    _refused(lambda: v.output_dir(f, "--out"), "--out", str(f), "not one")
    _refused(lambda: v.output_dir(f / "sub", "--out"), "--out", str(f), "not a directory")


def test_unwritable_locations(tmp_path, monkeypatch):
    # The checks use os.access; root passes every permission test, so deny writes
    # below tmp_path by replacing os.access in the module under test.
    real = os.access

    def access(p, mode):
        if mode & os.W_OK and str(p).startswith(str(tmp_path)):
            return False
        return real(p, mode)

    monkeypatch.setattr(v.os, "access", access)
    _refused(lambda: v.output_file(tmp_path / "x.json", "--write"), "--write", "writable",
             str(tmp_path))
    _refused(lambda: v.output_dir(tmp_path, "--out"), "--out", "not writable")
    _refused(lambda: v.output_dir(tmp_path / "new", "--out"), "--out", "cannot be created",
             str(tmp_path))


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write to read-only directories")
def test_read_only_directory_for_real(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        _refused(lambda: v.output_file(ro / "x.json", "--write"), "--write", str(ro))
        _refused(lambda: v.output_dir(ro / "new", "--out"), "--out", str(ro))
    finally:
        ro.chmod(0o700)
