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
