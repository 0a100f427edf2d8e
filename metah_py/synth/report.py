"""JSON forms shared by ``metah analyze`` (requirements) and ``metah synthesize``."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from metah_py.model import System
from metah_py.model.synth import Dim
from metah_py.synth.expr import dim_of
from metah_py.synth.requirements import Requirements
from metah_py.validate.synth import quantity_dims

__all__ = ["frac", "requirement_dims", "requirements_json"]


def frac(x: Fraction | None) -> str | None:
    """An exact rational as ``"num/den"`` (``"3/1"`` for an integer)."""
    return None if x is None else f"{x.numerator}/{x.denominator}"


def requirement_dims(system: System) -> dict[str, Dim]:
    """Constraint name -> dimension of its sides (for rendering values)."""
    out: dict[str, Dim] = {}
    for app in system.applications:
        dims = quantity_dims(app)
        for c in app.constraints:
            out[c.name] = dim_of(c.left, dims)
    return out


def requirements_json(reqs: list[Requirements]) -> list[dict[str, Any]]:
    return [
        {
            "application": r.application,
            "holds": r.holds,
            "constraints": [
                {"name": c.name, "mode": c.mode, "holds": c.holds, "left": frac(c.left),
                 "right": frac(c.right), "line": c.span.line}
                for c in r.constraints
            ],
            "harmonic": [
                {"processes": list(h.processes), "holds": h.holds,
                 "violations": [list(v) for v in h.violations], "line": h.span.line}
                for h in r.harmonic
            ],
        }
        for r in reqs
    ]
