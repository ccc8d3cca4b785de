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
