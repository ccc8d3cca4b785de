"""The validation report as a Markdown table (``aeroplate validation --out``)."""

from __future__ import annotations


def markdown(report) -> str:
    """validation.md: one row per comparison, then the sensitivities and the notes."""
    lines = ["# Validation", "",
             f"{sum(r.passed for r in report.cases)} of {len(report.cases)} rows within their "
             f"tolerance ({'quick run' if report.quick else 'full run'}).", "",
             "| case | quantity | value | reference | kind | error | tolerance | passed |",
             "|---|---|---|---|---|---|---|---|"]
    for r in report.cases:
        lines.append(f"| {r.name} | {r.quantity} | {r.value:.4g} | {r.reference:.4g} | "
                     f"{r.reference_kind} | {100 * r.relative_error:+.1f} % | "
                     f"{100 * r.tolerance:.1f} % | {'yes' if r.passed else 'NO'} |")
    lines += ["", "## References and tolerances", ""]
    seen = set()
    for r in report.cases:
        if (r.name, r.why) in seen:
            continue
        seen.add((r.name, r.why))
        lines.append(f"- **{r.name}**: {r.source}. Tolerance: {r.why}.")
    if report.sensitivity:
        lines += ["", "## Sensitivity of the AGARD 445.6 flutter results", "",
                  "| case | lattice | aerodynamics | U_f (m/s) | index | frequency ratio |",
                  "|---|---|---|---|---|---|"]
        for s in report.sensitivity:
            lines.append(f"| {s.name} | {s.lattice} | {s.aero} | {s.flutter_speed_m_s:.2f} | "
                         f"{s.flutter_speed_index:.4f} | {s.frequency_ratio:.4f} |")
    if report.notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in report.notes]
    return "\n".join(lines) + "\n"
