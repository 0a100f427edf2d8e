"""Load one model file and validate it: the text-to-checked-model stage every entry point
(the commands, the generated runtime, the textX generator) starts with."""

from __future__ import annotations

from dataclasses import dataclass

from metah_py.diagnostics import Diagnostic, Diagnostics
from metah_py.lang import load_file
from metah_py.model import System
from metah_py.validate import validate

__all__ = ["Loaded", "load_checked"]


@dataclass(frozen=True)
class Loaded:
    path: str
    system: System | None
    diagnostics: list[Diagnostic]

    @property
    def ok(self) -> bool:
        return self.system is not None and not any(
            d.severity.value == "error" for d in self.diagnostics
        )


def load_checked(path: str) -> Loaded:
    """Parse and validate one model file; all diagnostics, sorted by position."""
    diags = Diagnostics()
    system = load_file(path, diags)
    if system is not None and not diags.has_errors:
        diags.extend(validate(system))
    elif system is not None:
        # Still report reference problems alongside value errors: one pass, every error.
        diags.extend(validate(system))
    return Loaded(path, system, diags.sorted())
