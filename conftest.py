"""Shared fixtures for the tests and the docstring examples: an isolated disk cache and the default
model, built once per session."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _isolated_cache(tmp_path_factory):
    """Point the disk cache at a fresh folder so tests neither read nor litter the user's."""
    path = tmp_path_factory.mktemp("aeroplate-cache")
    old = os.environ.get("AEROPLATE_CACHE_DIR")
    os.environ["AEROPLATE_CACHE_DIR"] = str(path)
    yield path
    if old is None:
        os.environ.pop("AEROPLATE_CACHE_DIR", None)
    else:
        os.environ["AEROPLATE_CACHE_DIR"] = old


@pytest.fixture(scope="session")
def default_model(_isolated_cache):
    import aeroplate

    return aeroplate.build(aeroplate.Case.default())


@pytest.fixture
def fail_march(monkeypatch):
    """``fail_march(n)``: from now on the n-th call of ``CoupledSystem.march`` raises
    DivergenceError("ran away (injected)"); the others march as usual.  Returns the list
    of calls made (clear it to count again)."""
    from aeroplate.aeroelastic.system import CoupledSystem
    from aeroplate.errors import DivergenceError

    real = CoupledSystem.march

    def install(n: int) -> list:
        calls: list = []

        def march(self, *args, **kw):
            calls.append(1)
            if len(calls) == n:
                raise DivergenceError("ran away (injected)")
            return real(self, *args, **kw)

        monkeypatch.setattr(CoupledSystem, "march", march)
        return calls

    return install



class WrittenFigures:
    """The matplotlib figures handed to the one figure writer (``figures``) and the check of
    the figure rules of docs/figures.md on them (``check``)."""

    def __init__(self):
        self.figures = []

    def __len__(self):
        return len(self.figures)

    def check(self, what: str = "") -> None:
        """No axis with data shows an offset or a multiplier, and both its axes are
        labelled (an x axis may be labelled on a panel it is shared with)."""
        assert self.figures, f"{what}: no figure was written"
        for fig in self.figures:
            for ax in fig.get_axes():
                if ax.get_label() == "<colorbar>" or not (ax.lines or ax.collections):
                    continue
                assert ax.yaxis.get_offset_text().get_text() == "", what
                assert ax.xaxis.get_offset_text().get_text() == "", what
                assert ax.get_ylabel(), (what, ax.get_title())
                assert ax.get_xlabel() or any(
                    o is not ax and o.get_shared_x_axes().joined(ax, o)
                    for o in fig.get_axes()), (what, ax.get_title())


@pytest.fixture
def written_figures(monkeypatch):
    """Every figure written while the test runs (:class:`WrittenFigures`)."""
    import aeroplate.storage as storage

    written, real = WrittenFigures(), storage.write_figure

    def capture(path, fig, **kw):
        written.figures.append(fig)
        return real(path, fig, **kw)
    monkeypatch.setattr(storage, "write_figure", capture)
    return written
