"""The numbers the pages quote from runs (the ``<!-- generated: NAME -->`` blocks written by
``docs/_hooks/generated.py``) are what the code gives today."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("generated", ROOT / "docs" / "_hooks" /
                                               "generated.py")
generated = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(generated)

#: columns a block's page says round-off moves (docs/model-choices.md, "Caveats": where the
#: published configuration's frequency stepping stops, and whether it stops at an angle),
#: left out of the comparison
ROUND_OFF_COLUMNS = {"model-choices-published-headline": (4,)}

#: rows whose every value round-off moves, left out of every comparison: the
#: "participation" ROM rule ranks eigenvalues by residues that are ill-conditioned in the
#: far-wake cluster, so the modes it keeps differ between CPU kernels (measured: Haswell
#: and SkylakeX kernels give different rows; docs/reproducibility.md)
ROUND_OFF_ROWS = ("rom_participation", '`"participation"`')

NUMBER = re.compile(r"[-+]?\d+(?:\.(\d+))?(?:e([-+]?\d+))?")


def _same_to_the_last_digit(page: str, run: str) -> bool:
    """The texts are equal but for numbers, and each number of the page is the run's to one
    unit of the last digit the page shows: a value that round-off (a BLAS kernel, a thread
    count; docs/reproducibility.md: 1e-8 relative) puts on a rounding boundary may round
    either way, and nothing else may differ."""
    if NUMBER.sub("#", page) != NUMBER.sub("#", run):
        return False
    for a, b in zip(NUMBER.finditer(page), NUMBER.finditer(run)):
        decimals = len(a.group(1) or "")
        exponent = int(a.group(2) or 0)
        unit = 10.0 ** (exponent - decimals)
        if abs(float(a.group(0)) - float(b.group(0))) > 1.0001 * unit:
            return False
    return True


def _without(table: str, name: str) -> str:
    """A Markdown table without the columns of ROUND_OFF_COLUMNS[name]."""
    drop = ROUND_OFF_COLUMNS.get(name, ())
    rows = []
    for line in table.split("\n"):
        if not line.startswith("|"):
            rows.append(line)
            continue
        cells = line.strip().strip("|").split("|")
        if cells[0].strip() in ROUND_OFF_ROWS:
            continue
        rows.append("|" + "|".join(c for k, c in enumerate(cells) if k not in drop) + "|")
    return "\n".join(rows)


def test_every_generated_block_has_its_run_and_every_run_its_block():
    where = generated.pages()
    assert set(where) == set(generated.BLOCKS), (sorted(where), sorted(generated.BLOCKS))
    for name, page in where.items():
        assert generated.blocks(page.read_text())[name].strip(), f"{page.name}: {name} empty"


def test_the_comparison_tells_a_changed_number_from_a_rounding():
    # the check below is only as good as this comparison
    assert _same_to_the_last_digit("| -25.0 % | 13 |", "| -25.1 % | 13 |")
    assert not _same_to_the_last_digit("| -25.0 % | 13 |", "| -25.2 % | 13 |")
    assert not _same_to_the_last_digit("| -25.0 % | 13 |", "| -25.0 % | 9 |")
    assert not _same_to_the_last_digit("| missing |", "| -25.0 % |")
    assert _same_to_the_last_digit("3.7e-05", "3.8e-05")
    assert _without("| a | b | c |\n|---|---|---|", "model-choices-published-headline") == \
        "| a | b | c |\n|---|---|---|"  # fewer than 5 columns: nothing to drop
    assert _without("| a | b | c | d | e | f |", "model-choices-published-headline") == \
        "| a | b | c | d | f |"
    assert not _same_to_the_last_digit("3.7e-05", "3.7e-04")
    assert _without("| a | b |\n| rom_participation | 3 |\n| km_20 | 4 |", "x") == \
        "| a | b |\n| km_20 | 4 |"


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(generated.BLOCKS))
def test_a_generated_block_is_what_the_run_gives(name):
    page = generated.pages()[name]
    shown = _without(generated.blocks(page.read_text())[name], name)
    run = _without(generated.BLOCKS[name]().strip("\n"), name)
    assert _same_to_the_last_digit(shown, run), (
        f"{page.name}: block {name!r} differs from the run; rewrite it with "
        f"`python docs/_hooks/generated.py {name}`\npage:\n{shown}\nrun:\n{run}")
