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


class PageQuotes:
    """The check that a page quotes the number a run gives (issue: docs whose numbers cannot
    drift): ``quotes(page, pattern, *values)`` finds ``pattern`` (a regular expression whose
    groups are the quoted numbers) in ``docs/<page>`` or ``README.md``, exactly once, and
    checks each group against the run's value to one unit of the last digit the page shows
    (a value that round-off puts on a rounding boundary may round either way; nothing else
    may differ).  ``values`` are numbers, or None for a group that is not a number to check.
    Returns the match."""

    ROOT = os.path.dirname(os.path.abspath(__file__))

    def text(self, page: str) -> str:
        path = os.path.join(self.ROOT, page if page == "README.md" else os.path.join("docs", page))
        with open(path, encoding="utf-8") as f:
            return f.read()

    def __call__(self, page: str, pattern: str, *values):
        import re

        found = list(re.finditer(pattern, self.text(page), flags=re.M))
        assert len(found) == 1, f"{page}: {pattern!r} found {len(found)} times, expected once"
        m = found[0]
        assert len(m.groups()) == len(values), (pattern, m.groups(), values)
        for quoted, value in zip(m.groups(), values):
            if value is None:
                continue
            assert quoted is not None, (page, pattern)
            assert self.same(quoted, value), \
                f"{page} quotes {quoted} where the run gives {value!r} ({pattern!r})"
        return m

    @staticmethod
    def same(quoted: str, value: float) -> bool:
        """``quoted`` (text such as "-25.0", "3.7e4", "1,870") is ``value`` to one unit of its
        last digit."""
        import re

        q = quoted.replace(",", "").replace("\u2212", "-")
        m = re.fullmatch(r"([-+]?\d+)(?:\.(\d+))?(?:e([-+]?\d+))?", q)
        assert m, f"not a number: {quoted!r}"
        unit = 10.0 ** (int(m.group(3) or 0) - len(m.group(2) or ""))
        return abs(float(q) - float(value)) <= 1.0001 * unit


@pytest.fixture
def quotes():
    """See :class:`PageQuotes`."""
    return PageQuotes()
