"""Text of synthesis results and requirement checks (strings only; commands print)."""

from __future__ import annotations

from fractions import Fraction

from metah_py.lang.quantities import dim_unit, exact_decimal
from metah_py.lang.times import format_time
from metah_py.model.synth import TIME, Dim
from metah_py.synth.determine import FreeItem
from metah_py.synth.requirements import Requirements

__all__ = ["format_value", "render_free", "render_requirements"]


def format_value(value: Fraction | None, dim: Dim) -> str:
    """An exact SI value for people: ``2.95 m``, ``150 ms``, ``1/3 m/s (~0.333333)``."""
    if value is None:
        return "undefined"
    if dim == TIME and (value * 10**9).denominator == 1:
        return format_time(int(value * 10**9))
    unit = "" if dim == (0, 0) else " " + dim_unit(dim)
    dec = exact_decimal(value)
    if dec is not None and len(dec) <= 24:
        return f"{dec}{unit}"
    return f"{value}{unit} (~{float(value):.6g})"


def render_free(items: list[FreeItem]) -> str:
    lines = ["Free choices (run 'metah synthesize' to choose them):"]
    for it in items:
        lines.append(f"  {it.name} in {it.domain}   ({it.span})")
    return "\n".join(lines) + "\n"


def render_requirements(reqs: list[Requirements], dims: dict[str, Dim]) -> str:
    """``Constraints:`` / ``Harmonic:`` sections; ``dims`` maps constraint names to the
    dimension of their sides."""
    lines: list[str] = []
    for r in reqs:
        if r.constraints:
            lines.append(f"Constraints ({r.application}):")
            for c in r.constraints:
                where = f" in mode {c.mode}" if c.mode else ""
                verdict = "holds" if c.holds else "VIOLATED"
                d = dims.get(c.name, (0, 0))
                lines.append(f"  {c.name}{where}: {verdict} ({format_value(c.left, d)} vs "
                             f"{format_value(c.right, d)})")
        for h in r.harmonic:
            if h.holds:
                lines.append(f"Harmonic periods ({r.application}): hold")
            else:
                pairs = ", ".join(f"{a}/{b}" for a, b in h.violations)
                lines.append(f"Harmonic periods ({r.application}): VIOLATED by {pairs}")
    return "\n".join(lines) + ("\n" if lines else "")
