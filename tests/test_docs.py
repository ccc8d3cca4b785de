"""The documentation site: it builds strictly, covers every CLI command, every document
the code cites exists, and docs/verification.md names every test function (and no other).

The site is built offline with MkDocs and mkdocstrings (the ``docs`` extra, also in the
``test`` extra).  ``--strict`` turns every warning into a failure: broken links and
anchors between pages, files missing from the navigation, and docstrings that griffe
cannot parse as numpydoc.
"""

from __future__ import annotations

import ast
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
SRC = ROOT / "src" / "aeroplate"

# Names of files that the package writes into an output folder: a mention of one is an
# output, not a citation of a document in the repository.
WRITTEN_BY_THE_PACKAGE = {"summary.md", "report.md", "model_choices.md", "validation.md"}


def test_site_builds_strictly(tmp_path):
    if importlib.util.find_spec("mkdocs") is None:
        pytest.fail("mkdocs is not installed: pip install -e '.[test]' (or '.[docs]')")
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
         "-d", str(tmp_path / "site")],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stderr}\n{proc.stdout}"
    for page in ("index", "model", "reference-case", "cli", "verification", "limits"):
        assert (tmp_path / "site" / f"{page}.html").is_file(), page
    # the generated table of case-field ranges replaced its marker
    assert "case-field-ranges" not in (tmp_path / "site" / "reference-case.html").read_text()


def _command_paths(group, prefix: str = "") -> list[str]:
    """Full names ("modes", "case show") of every leaf command under a click group."""
    out = []
    for name, command in sorted(group.commands.items()):
        full = f"{prefix}{name}"
        sub = getattr(command, "commands", None)
        if sub:
            out += _command_paths(command, f"{full} ")
        else:
            out.append(full)
    return out


def test_every_cli_command_has_a_section():
    import typer

    import aeroplate.cli

    commands = _command_paths(typer.main.get_command(aeroplate.cli.app))
    assert "case show" in commands and "modes" in commands  # the walk reaches both levels
    text = (DOCS / "cli.md").read_text()
    headings = set(re.findall(r"^## `?aeroplate ([^`\n]+?)`?\s*$", text, flags=re.M))
    missing = [c for c in commands if c not in headings]
    assert not missing, (f"docs/cli.md lacks a '## aeroplate <command>' section for: "
                         f"{', '.join(missing)}")


def _source_files():
    for path in sorted(SRC.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts and path.suffix in (
                ".py", ".md", ".toml", ".txt", ".csv", ".json", ".cfg"):
            yield path


MD_TOKEN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_./-]*\.md\b")


def test_cited_documents_exist():
    missing = []
    for path in _source_files():
        for lineno, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            for token in MD_TOKEN.findall(line):
                if Path(token).name in WRITTEN_BY_THE_PACKAGE:
                    continue
                if not ((ROOT / token).is_file() or (path.parent / token).is_file()):
                    missing.append(f"{path.relative_to(ROOT)}:{lineno}: {token}")
    assert not missing, "cited documents that are not in the repository:\n" + "\n".join(missing)


SECTION_CITATION = re.compile(
    r"docs/model\.md,?\s+sections?\s+(\d+(?:\.\d+)?(?:\s*(?:,|and|-)\s*\d+(?:\.\d+)?)*)")


def _model_sections() -> set[str]:
    text = (DOCS / "model.md").read_text()
    return set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)\.? ", text, flags=re.M))


def test_cited_model_sections_exist():
    # "docs/model.md section 6.3" (or "sections 4-6", "sections 6.3, 7, 8") must name
    # sections that docs/model.md has: the numbering is a contract with the code.
    sections = _model_sections()
    assert {"1", "2.2", "3.4", "6.4", "10"} <= sections  # the fixed numbering is parsed
    wrong = []
    for path in _source_files():
        text = path.read_text(errors="replace")
        for match in SECTION_CITATION.finditer(" ".join(text.split())):
            for number in re.findall(r"\d+(?:\.\d+)?", match.group(1)):
                if number not in sections:
                    wrong.append(f"{path.relative_to(ROOT)}: docs/model.md section {number}")
    assert not wrong, "citations of sections that docs/model.md lacks:\n" + "\n".join(wrong)


TEST_NAME = re.compile(r"`(test_\w+\.py)::(test_\w+)`")


def _named_tests() -> set[tuple[str, str]]:
    """(file, test) for every `file.py::test_name` that docs/verification.md names."""
    return set(TEST_NAME.findall((DOCS / "verification.md").read_text()))


def _test_functions() -> set[tuple[str, str]]:
    """(file, test) for every test function of tests/test_*.py, read from the syntax tree:
    module-level ``def test_*`` and the ``test_*`` methods of ``Test*`` classes.  A
    parametrized test is one function, so it counts once."""
    found = set()
    for path in sorted((ROOT / "tests").glob("test_*.py")):
        for node in ast.parse(path.read_text(), filename=str(path)).body:
            body = node.body if (isinstance(node, ast.ClassDef)
                                 and node.name.startswith("Test")) else [node]
            found |= {(path.name, f.name) for f in body
                      if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
                      and f.name.startswith("test_")}
    return found


def test_tests_named_in_the_verification_table_exist():
    # docs/verification.md names each check's test as `file.py::test_name`; a renamed or
    # removed test must not leave the table pointing at nothing.
    named = _named_tests()
    assert len(named) > 50  # the table is parsed
    missing = sorted(f"{f}::{t}" for f, t in named - _test_functions())
    assert not missing, ("docs/verification.md names tests that do not exist:\n"
                         + "\n".join(missing))


def test_every_test_is_named_on_the_verification_page():
    # docs/verification.md opens with "Every check the test suite makes": a test added
    # without its row there (what it checks, against what, how tight, and why) makes the
    # page's first sentence false.
    found = _test_functions()
    assert len({f for f, _ in found}) > 20 and len(found) > 200  # the tests are parsed
    missing = sorted(f"{f}::{t}" for f, t in found - _named_tests())
    assert not missing, (
        f"docs/verification.md does not name {len(missing)} test function(s) of tests/; "
        "give each a row (check | reference | tolerance | why | test), naming it as "
        "`file.py::test_name`:\n" + "\n".join(missing))


# -- the Python examples of the pages, run as written ----------------------------------------

# What a page's examples read that a reader makes first, with the commands the page gives.
EXAMPLE_SETUP = {
    "sweeps.md": [["sweep", "--example"], ["sweep", "example.toml", "--out", "example.zarr",
                                           "--workers", "2"]],
    "measurements.md": [["measured", "synthesize", "--out", "my_campaign"]],
}
NOT_RUN = "<!-- not run by the tests:"


def _python_examples(page: Path) -> list[str]:
    """The ```python blocks of a page, in order, but those marked not run (the comment
    NOT_RUN on the line before, saying why)."""
    blocks = []
    for m in re.finditer(r"^```python\n(.*?)^```", page.read_text(), re.S | re.M):
        before = page.read_text()[:m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        if not before.startswith(NOT_RUN):
            blocks.append(m.group(1))
    return blocks


EXAMPLE_PAGES = sorted(p.name for p in [*DOCS.glob("*.md"), ROOT / "README.md"]
                       if _python_examples(p))


def test_the_example_pages_are_found():
    # the slow test below runs these; a page whose examples stop being found is a failure
    assert {"README.md", "design-gusts.md", "flutter-branches.md", "sweeps.md",
            "measurements.md"} <= set(EXAMPLE_PAGES)


@pytest.mark.slow
@pytest.mark.parametrize("name", EXAMPLE_PAGES)
def test_the_python_examples_of_a_page_run_as_written(name, tmp_path):
    # A page's blocks run in order in one interpreter (a later block uses the names of an
    # earlier one, as a reader's session would), in an empty folder, after the commands
    # the page tells the reader to run first.
    page = ROOT / name if name == "README.md" else DOCS / name
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg")
    for argv in EXAMPLE_SETUP.get(name, []):
        proc = subprocess.run([sys.executable, "-c", "from aeroplate.cli import run; run()",
                               *argv], cwd=tmp_path,
                              env=env, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr[-2000:]
        if argv == ["sweep", "--example"]:
            (tmp_path / "example.toml").write_text(proc.stdout)
    script = tmp_path / "examples.py"
    script.write_text("\n\n".join(_python_examples(page)))
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, f"{name}:\n{proc.stderr[-3000:]}"
