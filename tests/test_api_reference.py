"""The API reference is generated from the docstrings (``docs/api/*.md``, mkdocstrings with
the numpy style); these tests read the docstrings with the same parser (griffe) and check
what the generated pages will say against the code: every documented parameter exists and
shows the signature's default, and every name the README and the guides call is on a
reference page.  A docstring that lists several parameters on one line
(``a, b : ...``) used to make the pages show the first one's default for all of them."""

from __future__ import annotations

import ast
import re
from functools import cache
from pathlib import Path

import pytest

griffe = pytest.importorskip("griffe")

ROOT = Path(__file__).resolve().parent.parent
API = ROOT / "docs" / "api"
GUIDES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


@cache
def _package():
    return griffe.load("aeroplate", search_paths=[str(ROOT / "src")],
                       docstring_parser="numpy", resolve_aliases=True)


def _rendered() -> list[str]:
    """The objects that the reference pages render (``::: dotted.path`` lines)."""
    paths = []
    for page in sorted(API.glob("*.md")):
        paths += re.findall(r"^::: ([\w.]+)\s*$", page.read_text(), flags=re.M)
    return paths


def _get(path: str):
    obj = _package()[path.removeprefix("aeroplate.")] if path != "aeroplate" else _package()
    return obj.final_target if obj.is_alias else obj


def _public_members(obj):
    """What mkdocstrings shows of a module or class: its public members with a docstring
    (``filters: ["!^_"]``, ``show_if_no_docstring: false``); a module shows the objects it
    defines and those it lists in ``__all__``."""
    exported = set(getattr(obj, "exports", None) or ())
    for name, member in obj.members.items():
        if name.startswith("_"):
            continue
        if member.is_alias:
            if name not in exported:
                continue
            try:
                member = member.final_target
            except Exception:  # an alias to something outside the package
                continue
        if member.is_module:
            continue
        if member.docstring is None:
            continue
        yield member


def _documented() -> dict[str, object]:
    """Every function, method and class the reference renders, by dotted path."""
    out: dict[str, object] = {}

    def visit(obj):
        if obj.path in out:
            return
        if obj.is_function or obj.is_class:
            out[obj.path] = obj
        if obj.is_module or obj.is_class:
            for member in _public_members(obj):
                if member.is_function or member.is_class:
                    visit(member)
    for path in _rendered():
        visit(_get(path))
    return out


def _parameter_sections(obj):
    if obj.docstring is None:
        return []
    sections = obj.docstring.parse("numpy")
    return [p for s in sections if s.kind.value in ("parameters", "other parameters")
            for p in s.value]


def _signature(obj) -> dict[str, str | None]:
    """Parameter name -> default as source text (None when required)."""
    if obj.is_class:
        params = obj.parameters  # dataclass fields or __init__ (merge_init_into_class)
    else:
        params = obj.parameters
    out = {}
    for p in params:
        if p.name in ("self", "cls"):
            continue
        out[p.name.lstrip("*")] = None if p.default is None else str(p.default)
    return out


def _same(a: str, b: str) -> bool:
    try:
        return ast.literal_eval(a) == ast.literal_eval(b)
    except (ValueError, SyntaxError):
        return a.replace(" ", "") == b.replace(" ", "")


def test_the_reference_renders_the_public_api():
    # the walk must find the package's entry points, or the checks below check nothing
    found = _documented()
    for path in ("aeroplate.model.Model.flutter", "aeroplate.case.Lattice",
                 "aeroplate.analyses.harmonic_balance.curves.frequency_response_hb",
                 "aeroplate.structure.modal.StructuralModel"):
        assert path in found, path
    assert len(found) > 200, len(found)


def test_every_documented_parameter_exists_and_shows_its_default():
    wrong = []
    for path, obj in _documented().items():
        try:
            signature = _signature(obj)
        except Exception:  # a class without parameters (not a dataclass, no __init__)
            continue
        for entry in _parameter_sections(obj):
            name = entry.name.lstrip("*")
            if name not in signature:
                wrong.append(f"{path}: documents {name!r}, which is not a parameter "
                             f"({', '.join(signature) or 'none'})")
                continue
            shown, actual = entry.default, signature[name]
            if actual is None:
                continue  # required: the page shows "required"
            if shown is None or not _same(str(shown), actual):
                wrong.append(f"{path}: {name!r} shows default {shown!r}, the signature "
                             f"has {actual!r}")
    assert not wrong, "\n".join(wrong)


def _attribute_entries(obj) -> list[str]:
    if obj.docstring is None:
        return []
    return [a.name for section in obj.docstring.parse("numpy")
            if section.kind.value == "attributes" for a in section.value]


def test_a_parameters_section_documents_every_parameter():
    # a parameter missing from a section that documents the others is usually a second
    # entry written on another's line ("speed : m/s; alpha0_deg : deg"), which the page
    # then shows as part of the first one's description
    missing = []
    for path, obj in _documented().items():
        try:
            signature = _signature(obj)
        except Exception:
            continue
        entries = {e.name.lstrip("*") for e in _parameter_sections(obj)}
        if entries:
            missing += [f"{path}: {name!r} is not documented" for name in signature
                        if name not in entries]
        if obj.docstring is not None:
            for line in obj.docstring.value.splitlines():
                if re.match(r"^\s*[A-Za-z_]\w* : .*; [A-Za-z_]\w* : ", line):
                    missing.append(f"{path}: two entries on one line: {line!r}")
    assert not missing, "\n".join(missing)


def test_every_documented_attribute_exists():
    # an Attributes entry names fields or properties of its class ("a, b (unit) : ..." is
    # one row for a and b); a prose line that the parser took for an entry fails here
    wrong = []
    for path, obj in _documented().items():
        if not obj.is_class:
            continue
        for entry in _attribute_entries(obj):
            for name in entry.split(","):
                name = re.sub(r"\s*\([^)]*\)$", "", name.strip())
                if name not in obj.all_members:
                    wrong.append(f"{path}: documents attribute {name!r} (entry {entry!r}), "
                                 f"which it does not have")
    assert not wrong, "\n".join(wrong)


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def _called_names() -> set[tuple[str, str]]:
    """(guide, name) for every aeroplate name imported, and every attribute used, in the
    Python examples of the README and the guides."""
    out = set()
    for page in GUIDES:
        for block in _python_blocks(page.read_text()):
            tree = ast.parse(block)
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
                        "aeroplate"):
                    out |= {(page.name, f"{node.module}.{a.name}") for a in node.names}
                elif isinstance(node, ast.Attribute):
                    dotted = _dotted(node)
                    if dotted is not None and dotted.startswith("aeroplate."):
                        out.add((page.name, dotted))
                    elif not (isinstance(node.value, ast.Attribute)
                              and (_dotted(node.value) or "").startswith("aeroplate")):
                        out.add((page.name, node.attr))
    return out


def _dotted(node) -> str | None:
    """``a.b.c`` of an attribute chain on a name, else None."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return ".".join([node.id, *reversed(parts)])


def test_every_name_the_guides_call_is_in_the_reference():
    documented = _documented()
    short = {}
    for path, obj in documented.items():
        short.setdefault(path.rsplit(".", 1)[-1], path)
        if obj.is_class:  # what its page shows: members with a docstring, and the
            for name, member in obj.all_members.items():  # entries of its Attributes
                try:
                    shown = member.docstring is not None
                except Exception:  # an inherited alias outside the package
                    shown = False
                if not name.startswith("_") and shown:
                    short.setdefault(name, f"{path}.{name}")
            for name in _attribute_entries(obj):
                short.setdefault(name, f"{path}.{name}")
    absent = []
    for page, name in sorted(_called_names()):
        if name.startswith("aeroplate."):
            where = _defined_at(name)
            if where is None:
                absent.append(f"{page}: uses {name}, which does not exist")
            elif where not in documented and not _is_module(where):
                absent.append(f"{page}: uses {name} ({where}), not on any reference page")
        elif name not in short and not _foreign(name):
            absent.append(f"{page}: calls .{name}, not on any reference page")
    assert not absent, "\n".join(absent)


def _defined_at(dotted: str) -> str | None:
    """Where the object a guide names is defined (``aeroplate.Case`` is
    ``aeroplate.case.Case``: the package exports its entry points lazily), or None."""
    import importlib
    import inspect
    parts = dotted.split(".")
    obj = importlib.import_module(parts[0])
    for k, part in enumerate(parts[1:], start=1):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            try:
                obj = importlib.import_module(".".join(parts[:k + 1]))
            except ImportError:
                return None
    if inspect.ismodule(obj):
        return obj.__name__
    owner = getattr(obj, "__module__", None)
    qualname = getattr(obj, "__qualname__", None)
    if owner is None or qualname is None:  # an attribute's value: documented with its owner
        return _defined_at(".".join(parts[:-1]))
    return f"{owner}.{qualname}"


def _is_module(path: str) -> bool:
    import importlib
    try:
        importlib.import_module(path)
    except ImportError:
        return False
    return True


def _foreign(name: str) -> bool:
    """Attributes of numpy, xarray, the standard library and the like, that the examples
    use on the objects they return (``.values``, ``.sel``, ``.max`` ...)."""
    import dataclasses
    import json
    import pathlib
    import time

    import distributed
    import numpy as np
    import xarray as xr
    for owner in (np, np.ndarray, xr, xr.Dataset, xr.DataArray, pathlib.Path, json, dict,
                  list, str, dataclasses, time, distributed.Client, distributed.LocalCluster):
        if hasattr(owner, name):
            return True
    return False
