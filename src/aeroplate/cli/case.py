"""Commands on case descriptions: ``aeroplate case ...``."""

from __future__ import annotations

import sys
from typing import Optional

import typer

from .common import _case, case_app, CaseOption, emit, JsonOption, say


# ----------------------------------------------------------------------------- case

@case_app.command("show")
def case_show(case: Optional[str] = CaseOption) -> None:
    """Print a case (the default one unless --case) as TOML."""
    sys.stdout.write(_case(case).to_toml())


@case_app.command("new")
def case_new(planform: str = typer.Option("trapezoid", "--planform", help="delta | trapezoid"),
             root_chord: float = typer.Option(..., "--root-chord", help="Root chord c (m)."),
             semi_span: Optional[float] = typer.Option(
                 None, "--semi-span", help="Semi-span b (m); a trapezoid needs it, a delta "
                 "derives it (c / tan(sweep))."),
             sweep_deg: Optional[float] = typer.Option(
                 None, "--sweep-deg", help="Leading-edge sweep (deg; default 45 for a delta, "
                 "0 for a trapezoid: a rectangle)."),
             thickness: float = typer.Option(..., "--thickness", help="Plate thickness h (m)."),
             clamp: str = typer.Option("0:1", "--clamp", help="START:END, the clamped part "
                                       "of the root as fractions of the root chord."),
             material: str = typer.Option("aluminium", "--material",
                                          help="aluminium | steel | pmma (typical values)."),
             zeta_1: Optional[float] = typer.Option(
                 None, "--damping", help="First-mode damping ratio (default 0.02, a generic "
                 "value: measure yours).")) -> None:
    """Print a case for a new wing (TOML) with the recommended model choices."""
    from ..case import GENERIC_ZETA_1, MATERIALS, PLANFORMS, Case
    from ..errors import InputError
    if planform not in PLANFORMS:
        raise InputError(f"--planform must be one of {', '.join(PLANFORMS)}; got {planform!r}")
    if material not in MATERIALS:
        raise InputError(f"--material must be one of {', '.join(MATERIALS)}; got {material!r}")
    parts = clamp.split(":")
    try:
        start, end = (float(p) for p in parts)
    except ValueError:
        raise InputError(f"--clamp must be START:END, fractions of the root chord (e.g. "
                         f"0.2:0.8); got {clamp!r}") from None
    if planform == "delta" and semi_span is not None:
        raise InputError("--semi-span applies to a trapezoid; a delta's is c / tan(sweep)")
    c = Case.new(planform, root_chord, semi_span, sweep_deg, thickness, (start, end),
                 material, GENERIC_ZETA_1 if zeta_1 is None else zeta_1)
    sys.stdout.write(c.to_toml())


@case_app.command("validate")
def case_validate(path: str = typer.Argument(..., help="Case file (TOML)."),
                  json_out: bool = JsonOption) -> None:
    """Check a case file: every key known, every value in its plausible range."""
    from ..case import Case
    c = Case.from_toml(path)
    data = {"file": str(path), "valid": True, "key": c.key()}
    if json_out:
        emit(data)
    else:
        say(f"{path}: valid case")
