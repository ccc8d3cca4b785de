"""The disk cache: a second build of the same case loads what the first stored."""

from __future__ import annotations

import dataclasses

import numpy as np

from aeroplate import Case, build
from aeroplate.case import FiniteElements
from aeroplate.structure import modal


def test_second_build_loads_from_the_cache(monkeypatch):
    case = dataclasses.replace(Case.default(), fe=FiniteElements(mesh_level=0))
    first = build(case).structure

    def fail(*args, **kwargs):
        raise AssertionError("rebuilt although cached")

    monkeypatch.setattr(modal, "build_structure", fail)
    second = build(case).structure
    np.testing.assert_array_equal(first.omega, second.omega)
    np.testing.assert_array_equal(first.modes, second.modes)
    np.testing.assert_array_equal(first.cubic.coefficients, second.cubic.coefficients)
    np.testing.assert_array_equal(first.shapes([0.381, 0.381]).dx,
                                  second.shapes([0.381, 0.381]).dx)
    assert second.youngs_modulus == first.youngs_modulus


def test_damping_change_needs_no_rebuild(monkeypatch):
    case = dataclasses.replace(Case.default(), fe=FiniteElements(mesh_level=0))
    build(case)
    monkeypatch.setattr(modal, "build_structure", lambda *a, **k: (_ for _ in ()).throw(
        AssertionError("rebuilt")))
    other = dataclasses.replace(case, damping=dataclasses.replace(case.damping, zeta_1=0.05))
    s = build(other).structure
    assert s.zeta_1 == 0.05


def test_cache_can_be_switched_off(monkeypatch, tmp_path):
    monkeypatch.setenv("AEROPLATE_CACHE_DIR", "off")
    case = dataclasses.replace(Case.default(), fe=FiniteElements(mesh_level=0))
    calls = []
    real = modal.build_structure
    monkeypatch.setattr(modal, "build_structure", lambda c: calls.append(1) or real(c))
    build(case)
    build(case)
    assert len(calls) == 2


def test_a_model_built_anew_computes_what_the_cached_model_computes(default_model):
    # Bit for bit: a sweep resumed in a fresh process, or on a machine whose cache is
    # cold, must write what the uninterrupted run wrote.  Before, a fresh build held its
    # cubic stiffness in another memory layout than the arrays loaded from the cache, and
    # the march's products differed by round-off (which a response near a runaway grows).
    cached = build(Case.default())  # the session's cache holds the default case
    fresh = build(Case.default(), use_cache=False)
    for name in ("coefficients", "jacobian_coefficients"):
        assert np.array_equal(getattr(fresh.structure.cubic, name),
                              getattr(cached.structure.cubic, name))
    a, b = (m.system("rom") for m in (fresh, cached))
    eq_a, eq_b = a.static(20.0, 1.0), b.static(20.0, 1.0)
    assert eq_a.tip_deflection == eq_b.tip_deflection
    pert = np.zeros(a.n_modes)
    pert[:3] = 1e-4
    run_a = a.march(20.0, 1.0, 0.05, initial=eq_a, perturbation=pert)
    run_b = b.march(20.0, 1.0, 0.05, initial=eq_b, perturbation=pert)
    assert np.array_equal(run_a.q, run_b.q)


def test_an_entry_built_by_other_code_is_not_read(monkeypatch, tmp_path):
    # Builds are bit-reproducible for one code; an entry of the same version built by
    # other code (before a numerical fix, say) must miss, not be read as this code's.
    from aeroplate import cache
    monkeypatch.setenv("AEROPLATE_CACHE_DIR", str(tmp_path))
    cache.store("probe", "key", {"a": np.arange(3.0)})
    assert cache.load("probe", "key") is not None
    monkeypatch.setattr(cache, "source_fingerprint", lambda: "other-code")
    assert cache.load("probe", "key") is None


def test_a_rom_system_from_the_cache_reads_only_the_static_map_of_the_spectrum(default_model):
    # The coupled system takes S = (A + B)^-1 T of the lattice's spectrum; with the ROM in
    # the cache that is all it needs of it, and the whole entry of the refined lattice (its
    # Schur vectors) is 124 MB: read whole, it took 1.8 s of a cold F2.  The map read alone
    # must be the spectrum's own, bit for bit (a model built anew computes what the cached
    # one does: the test above).
    default_model.system("rom")  # the ROM in the session's cache, whatever ran before
    model = build(Case.default())  # a new Model: nothing memoized on it yet
    system = model.system("rom")
    assert "aero_spectrum" not in model.__dict__
    assert np.array_equal(system.static_map, model.aero_spectrum.S)


def test_a_partial_read_of_an_entry_misses_when_a_field_is_absent(monkeypatch, tmp_path):
    from aeroplate import cache
    monkeypatch.setenv("AEROPLATE_CACHE_DIR", str(tmp_path))
    cache.store("probe", "key", {"a": np.arange(3.0), "b": np.ones(2)})
    assert list(cache.load("probe", "key", fields=("b",))) == ["b"]
    assert cache.load("probe", "key", fields=("b", "c")) is None


def _entries_of_three_codes(cache, monkeypatch, tmp_path):
    """A cache folder holding an entry of this code, one of other sources, one written
    before entries named their code, and a killed run's temporary file (two hours old)
    beside a running writer's (new); and, not the cache's, a user's own .npz file, a text
    file and a folder."""
    import os
    import time
    monkeypatch.setenv("AEROPLATE_CACHE_DIR", str(tmp_path))
    cache.store("probe", "this", {"a": np.arange(3.0)})
    real = cache.source_fingerprint
    monkeypatch.setattr(cache, "source_fingerprint", lambda: "other-code")
    cache.store("probe", "other", {"a": np.arange(4.0)})
    monkeypatch.setattr(cache, "source_fingerprint", real)
    np.savez(tmp_path / f"probe-{'1' * 24}.npz", a=np.arange(5.0))  # no code named in it
    old = tmp_path / f".probe-{'2' * 24}.abc.tmp.npz"
    old.write_bytes(b"x" * 10)
    two_hours_ago = time.time() - 7200
    os.utime(old, (two_hours_ago, two_hours_ago))
    (tmp_path / f".probe-{'3' * 24}.def.tmp.npz").write_bytes(b"y" * 10)
    np.savez(tmp_path / "userdata.npz", a=np.arange(6.0))
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / f"sub-{'4' * 24}.npz").mkdir()
    return old


#: the files of _entries_of_three_codes that are not the cache's
NOT_THE_CACHES = ("userdata.npz", "notes.txt", f"sub-{'4' * 24}.npz")


def test_the_cache_tells_the_entries_this_code_reads_from_stale_ones(monkeypatch, tmp_path):
    # Every change of the sources starts a new set of entries (the fingerprint is in their
    # key), so the old ones would stay on the disk for ever: the package must say which
    # entries it still reads, so that the others can be removed.
    from aeroplate import cache
    _entries_of_three_codes(cache, monkeypatch, tmp_path)
    c = cache.contents()
    assert (c.current_entries, c.stale_entries, c.leftover_files) == (1, 2, 1)
    this = tmp_path / f"{cache.entry_key('probe', 'this')}.npz"
    assert c.current_bytes == this.stat().st_size
    assert cache.written_by(this) == cache.code_stamp()
    # neither the new temporary file nor the files that are not the cache's
    assert c.bytes == sum(p.stat().st_size for p in tmp_path.iterdir() if p.is_file()
                          and p.name not in NOT_THE_CACHES) - 10


def test_clearing_stale_entries_keeps_what_this_code_reads(monkeypatch, tmp_path):
    from aeroplate import cache
    old = _entries_of_three_codes(cache, monkeypatch, tmp_path)
    removed, kept = cache.clear(stale_only=True)
    assert (removed.stale_entries, removed.leftover_files, removed.current_entries) == (2, 1, 0)
    assert (kept.current_entries, kept.stale_entries) == (1, 0)
    after = cache.contents()  # counted afresh from the folder
    assert (after.current_entries, after.stale_entries, after.leftover_files) == (1, 0, 0)
    assert not old.exists() and (tmp_path / f".probe-{'3' * 24}.def.tmp.npz").exists()
    assert not (tmp_path / f"probe-{'1' * 24}.npz").exists()
    np.testing.assert_array_equal(cache.load("probe", "this")["a"], np.arange(3.0))
    removed, kept = cache.clear()
    assert removed.current_entries == 1 and kept.entries == 0
    assert cache.contents().entries == 0 and cache.load("probe", "this") is None
    assert all((tmp_path / name).exists() for name in NOT_THE_CACHES)


def test_an_entry_that_cannot_be_opened_now_is_not_taken_for_a_stale_one(monkeypatch,
                                                                        tmp_path):
    # a passing failure to open (too many open files, an I/O error) says nothing of whose
    # the entry is: it must not be counted stale, and "clear --stale" must not remove it
    from aeroplate import cache
    monkeypatch.setenv("AEROPLATE_CACHE_DIR", str(tmp_path))
    path = cache.store("probe", "this", {"a": np.arange(3.0)})

    def busy(*args, **kwargs):
        raise OSError(24, "Too many open files")

    monkeypatch.setattr(cache.np, "load", busy)
    c = cache.contents()
    assert (c.current_entries, c.stale_entries) == (0, 0)
    cache.clear(stale_only=True)
    assert path.exists()


def test_a_reader_beside_a_clear_misses_without_calling_the_entry_damaged(monkeypatch,
                                                                         tmp_path):
    import warnings

    from aeroplate import cache
    monkeypatch.setenv("AEROPLATE_CACHE_DIR", str(tmp_path))
    path = cache.store("probe", "this", {"a": np.arange(3.0)})
    real = cache.np.load

    def removed_first(file, *args, **kwargs):  # a clear between exists() and the read
        path.unlink()
        return real(file, *args, **kwargs)

    monkeypatch.setattr(cache.np, "load", removed_first)
    monkeypatch.setattr(cache, "_WARNED", set())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert cache.load("probe", "this") is None
    assert not [w for w in caught if "damaged" in str(w.message)]


def test_storing_beside_many_stale_bytes_says_how_to_remove_them(monkeypatch, tmp_path):
    import warnings

    from aeroplate import cache
    _entries_of_three_codes(cache, monkeypatch, tmp_path)
    c = cache.contents()
    never_read = c.stale_bytes + c.leftover_bytes

    def hints_on_storing(threshold):
        monkeypatch.setattr(cache, "STALE_HINT_BYTES", threshold)
        monkeypatch.setattr(cache, "_HINTED", set())
        monkeypatch.setattr(cache, "_WARNED", set())
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            cache.store("probe", "again", {"a": np.ones(2)})
            cache.store("probe", "once-more", {"a": np.ones(3)})  # one hint per process
        return [str(w.message) for w in caught if "never reads" in str(w.message)]

    assert hints_on_storing(never_read + 1) == []  # below the threshold: no hint
    hints = hints_on_storing(never_read)
    assert len(hints) == 1 and "aeroplate cache clear --stale" in hints[0]
    # the stale entries' bytes count, not only the leftover's 10
    assert hints_on_storing(never_read - 10) != []


def test_a_cache_folder_that_cannot_be_listed_does_not_stop_a_store(monkeypatch, tmp_path):
    from pathlib import Path

    from aeroplate import cache
    monkeypatch.setenv("AEROPLATE_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(cache, "_HINTED", set())

    def unlistable(self):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "iterdir", unlistable)
    path = cache.store("probe", "this", {"a": np.arange(3.0)})
    assert path is not None and path.exists()


def test_cache_commands(monkeypatch, tmp_path, capsys):
    import json

    from aeroplate import cache
    from aeroplate.cli import main
    _entries_of_three_codes(cache, monkeypatch, tmp_path)
    assert main(["cache", "info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (info["directory"], info["current_entries"], info["stale_entries"]) == (
        str(tmp_path), 1, 2)
    assert main(["cache", "clear", "--stale", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["removed_entries"], out["remaining_entries"]) == (3, 1)
    assert main(["cache", "info"]) == 0
    assert "read by this version: 1" in capsys.readouterr().out


def test_a_cache_file_that_cannot_be_removed_exits_74(monkeypatch, tmp_path, capsys):
    from pathlib import Path

    from aeroplate import cache
    from aeroplate.cli import main
    _entries_of_three_codes(cache, monkeypatch, tmp_path)

    def refuse(self, missing_ok=False):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "unlink", refuse)
    assert main(["cache", "clear", "--json"]) == 74
    captured = capsys.readouterr()
    assert captured.out == "" and "cannot remove" in captured.err and str(tmp_path) in captured.err
