"""The rules of who may import whom (docs/architecture.md), read from the sources' imports.

Every import of a package module counts, also one inside a function (a lazy import is still
a dependency). A module may import its own layer and the layers below; the two physics
layers (the plate and the lattice) do not import each other; nothing imports the command
line; no module but the package's own __init__ reaches its names through the root.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src" / "aeroplate"

#: The layers, bottom up; a unit is a top-level module or sub-package of aeroplate.
LAYERS = (
    ("foundation", {"errors", "_version", "_arrays", "_toml", "_locks",
                    "runtime", "storage", "results", "signals", "reference", "cache"}),
    ("inputs", {"inputs", "geometry", "conventions", "case", "ranges"}),
    ("physics", {"structure", "aero", "gusts"}),
    ("coupled", {"aeroelastic"}),
    ("analyses", {"analyses", "plots"}),
    ("model", {"model"}),
    ("studies", {"studies", "measured", "validation"}),
    ("sweeps", {"sweeps"}),
    ("cli", {"cli"}),
)
LAYER_OF = {unit: k for k, (_, units) in enumerate(LAYERS) for unit in units}
#: Units of one layer that must not import each other.
APART = ({"structure", "aero"},)


def _unit(path: Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0].removesuffix(".py")


def _imports(path: Path):
    """(line, unit imported) for every import of an aeroplate module in a file."""
    rel = path.relative_to(SRC.parent).with_suffix("")
    package = list(rel.parts[:-1]) if rel.name != "__init__" else list(rel.parts[:-1])
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            names = [module] if node.module else [f"{module}.{a.name}" for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] != "aeroplate":
                continue
            yield node.lineno, parts[1] if len(parts) > 1 else "<root>"


def _violations():
    for path in sorted(SRC.rglob("*.py")):
        unit = _unit(path)
        if unit == "__init__":
            continue
        for line, target in _imports(path):
            where = f"{path.relative_to(SRC.parent)}:{line}"
            if target == unit:
                continue
            if target == "<root>":
                yield f"{where} imports the package root (import its module instead)"
                continue
            if target == "__init__" or target not in LAYER_OF:
                yield f"{where} imports {target!r}, a unit without a layer (add it to LAYERS)"
                continue
            if LAYER_OF[target] > LAYER_OF[unit]:
                yield (f"{where}: {unit} ({LAYERS[LAYER_OF[unit]][0]}) imports {target} "
                       f"({LAYERS[LAYER_OF[target]][0]}), a layer above it")
            for apart in APART:
                if {unit, target} <= apart:
                    yield f"{where}: {unit} imports {target}; the two are kept apart"


def test_every_unit_has_a_layer():
    units = {_unit(p) for p in SRC.rglob("*.py")} - {"__init__"}
    assert units == set(LAYER_OF), (units - set(LAYER_OF), set(LAYER_OF) - units)


def test_no_import_crosses_the_layers_upwards():
    found = list(_violations())
    assert not found, "\n".join(found)


@pytest.mark.parametrize("source, expected", [
    ("from ..aeroelastic import CoupledSystem\n", "imports aeroelastic (coupled), a layer above"),
    ("from ..aero.vlm import build_lattice\n", "structure imports aero; the two are kept apart"),
    ("import aeroplate\n", "imports the package root"),
])
def test_the_rules_catch_what_they_forbid(tmp_path, monkeypatch, source, expected):
    # the checker itself: a structure module that imports upwards, across, or the root
    fake = SRC / "structure" / "_architecture_probe.py"
    monkeypatch.setattr(Path, "read_text", lambda self, *a, **k: source if self == fake
                        else Path.read_bytes(self).decode())
    monkeypatch.setattr(Path, "rglob", lambda self, pattern: iter([fake]) if self == SRC
                        else iter(()))
    found = list(_violations())
    assert len(found) == 1 and expected in found[0], found
