"""Helpers shared by subcommands: loading models with diagnostics, writing files."""

from __future__ import annotations

import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from metah_py.diagnostics import Diagnostic, Diagnostics, render_text
from metah_py.lang import load_file
from metah_py.model import System
from metah_py.validate import validate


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


def print_diagnostics(diags: list[Diagnostic]) -> None:
    sys.stderr.write(render_text(diags))


def write_files(files: dict[Path, str]) -> None:
    """Write all files or none: each goes to a temporary sibling first, then is renamed."""
    staged: list[tuple[str, Path]] = []
    try:
        for path, text in files.items():
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            staged.append((tmp, path))
        for tmp, path in staged:
            os.replace(tmp, path)
    finally:
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)
