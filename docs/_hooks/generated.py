"""Numbers that the pages quote from runs, written into the pages by this script.

A page block between the lines

    <!-- generated: NAME -->
    ...
    <!-- /generated -->

is the output of ``BLOCKS[NAME]()``, a run of the package: the page cannot quote a number
the code no longer gives without a test failing (``tests/test_generated_pages.py`` reruns
every block, marked slow, and compares it with the page to the last digit shown).

    python docs/_hooks/generated.py            # rerun every block and rewrite the pages
    python docs/_hooks/generated.py NAME ...   # only these
    python docs/_hooks/generated.py --check    # exit 1 and show the difference instead

The runs use one BLAS thread (``AEROPLATE_BLAS_THREADS=1``, docs/reproducibility.md); each
block names the command or function that gives its numbers.
"""

from __future__ import annotations

import difflib
import importlib.util
import os
import re
import sys
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
BEGIN = re.compile(r"^<!-- generated: ([\w-]+) -->$", flags=re.M)
END = "<!-- /generated -->"


def _example(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def rom_error_table() -> str:
    """docs/limits.md section 4: the modes 1-3 onset of each ROM rule and size against the
    full order, alpha0 = 0 (``python examples/rom_error_table.py``)."""
    import contextlib
    import io

    table = _example("rom_error_table")
    with contextlib.redirect_stdout(io.StringIO()):
        out = table.main(alphas=(0.0,))
    (ref,) = [b for b in out["reference"][0.0].boundaries if b.branch == "modes 1-3"]
    cells: dict[str, dict[int, str]] = {}
    for rule, size, _, boundary, got in out["rows"]:
        if boundary is not ref:
            continue
        cells.setdefault(rule, {})[size] = ("missing" if got is None else
                                            f"{100 * (got.speed / ref.speed - 1):+.1f} %")
    sizes = table.SIZES
    lines = [f"Full order: modes 1-3 onset at {ref.speed:.1f} m/s, {ref.frequency_hz:.1f} Hz.",
             "",
             "| `R_a` | " + " | ".join(str(s) for s in sizes) + " |",
             "|---|" + "---|" * len(sizes)]
    for rule in table.RULES:
        lines.append(f'| `"{rule}"` | ' + " | ".join(cells[rule][s] for s in sizes) + " |")
    return "\n".join(lines)


def harmonics_chosen() -> str:
    """docs/harmonic-balance.md: the H the criterion chooses for typical curves (study
    configuration, 2-25 Hz, ``aeroplate frequency-response --method hb``)."""
    import aeroplate
    from aeroplate.analyses.harmonic_balance import frequency_response_hb
    from aeroplate.studies.figures import study_case

    case, _ = study_case(aeroplate.Case.default())
    rom = aeroplate.build(case, warn=False).system("rom")
    rows = ["| U | alpha0 | gust amplitude | H | at | RMS change H to H + 2 | top energy |",
            "|---|---|---|---|---|---|---|"]
    for speed, alpha, amplitude in ((10.0, 0.0, 0.75), (20.0, 0.0, 0.75), (20.0, 1.0, 0.75),
                                    (20.0, 0.0, 1.5)):
        curve = frequency_response_hb(rom, speed, alpha, 2.0, 25.0, amplitude_deg=amplitude,
                                      stability=False)
        c = curve.convergence
        cap = " (the cap, not converged)" if not c.converged else ""
        rows.append(f"| {speed:g} m/s | {alpha:g} deg | {amplitude:g} deg | "
                    f"{c.harmonics}{cap} | {c.frequency_hz:.1f} Hz | {c.rms_change:.1e} | "
                    f"{c.top_energy_fraction:.1e} |")
    return "\n".join(rows)


def _model_choices(spec: str, figure: str) -> tuple[str, str]:
    """The model-choice study of a spec, run as a user runs it (``aeroplate sweep`` on one
    worker into a fresh store): its headline and boundary tables, and its figure written
    to docs/img/."""
    import shutil
    import subprocess
    import tempfile

    from aeroplate.plots.sweeps import model_choices_figure
    from aeroplate.sweeps.model_choices import boundary_table, headline_table, \
        read_model_choices

    with tempfile.TemporaryDirectory() as tmp:
        store = Path(tmp) / "study.zarr"
        command = shutil.which("aeroplate", path=str(Path(sys.executable).parent)) or \
            shutil.which("aeroplate")
        done = subprocess.run([command, "--quiet", "sweep",
                               str(ROOT / "examples" / "sweeps" / spec), "--out", str(store),
                               "--workers", "1"], stdout=subprocess.DEVNULL)
        # 1: some points stopped (a stepping that stopped is a result the tables show)
        if done.returncode not in (0, 1):
            raise RuntimeError(f"aeroplate sweep {spec} exited with {done.returncode}")
        mc = read_model_choices(store)
        if WRITE_FIGURES:
            model_choices_figure(mc, DOCS / "img" / figure)
        return headline_table(mc).strip("\n"), boundary_table(mc).strip("\n")


@cache
def _study() -> tuple[str, str]:
    return _model_choices("model_choices_study.toml", "model-choices-study.png")


@cache
def _published() -> tuple[str, str]:
    return _model_choices("model_choices.toml", "model-choices-published.png")


def model_choices_study_headline() -> str:
    """docs/model-choices.md: the headline table of the study configuration."""
    return _study()[0]


def model_choices_study_boundaries() -> str:
    """docs/model-choices.md: every stability boundary of the study configuration."""
    return _study()[1]


def model_choices_published_headline() -> str:
    """docs/model-choices.md: the headline table of the published configuration."""
    return _published()[0]


def model_choices_published_boundaries() -> str:
    """docs/model-choices.md: every stability boundary of the published configuration."""
    return _published()[1]


#: whether a run rewrites the figures too (the tests compare the text only)
WRITE_FIGURES = False

BLOCKS = {
    "rom-error-table": rom_error_table,
    "harmonics-chosen": harmonics_chosen,
    "model-choices-study-headline": model_choices_study_headline,
    "model-choices-study-boundaries": model_choices_study_boundaries,
    "model-choices-published-headline": model_choices_published_headline,
    "model-choices-published-boundaries": model_choices_published_boundaries,
}


def blocks(text: str) -> dict[str, str]:
    """{name: content} of the generated blocks of a page."""
    out = {}
    for m in BEGIN.finditer(text):
        end = text.index(END, m.end())
        out[m.group(1)] = text[m.end():end].strip("\n")
    return out


def pages() -> dict[str, Path]:
    """{block name: the page that holds it}."""
    where = {}
    for page in sorted([ROOT / "README.md", *DOCS.glob("*.md")]):
        for name in blocks(page.read_text()):
            where[name] = page
    return where


def replace(text: str, name: str, content: str) -> str:
    m = re.search(rf"^<!-- generated: {re.escape(name)} -->$", text, flags=re.M)
    end = text.index(END, m.end())
    return text[:m.end()] + "\n" + content.strip("\n") + "\n" + text[end:]


def main(argv: list[str]) -> int:
    global WRITE_FIGURES
    os.environ.setdefault("AEROPLATE_BLAS_THREADS", "1")
    check = "--check" in argv
    WRITE_FIGURES = not check
    names = [a for a in argv if not a.startswith("--")] or list(BLOCKS)
    where = pages()
    status = 0
    for name in names:
        page = where[name]
        text = page.read_text()
        new = BLOCKS[name]()
        old = blocks(text)[name]
        if check:
            if old != new.strip("\n"):
                status = 1
                sys.stdout.writelines(difflib.unified_diff(
                    (old + "\n").splitlines(True), (new + "\n").splitlines(True),
                    f"{page.name} ({name})", "the run"))
        else:
            page.write_text(replace(text, name, new))
            print(f"{page.relative_to(ROOT)}: {name} written")
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
