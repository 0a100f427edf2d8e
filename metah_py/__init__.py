"""metah-py: provably on-time robot behaviour software.

The public Python API (``docs/api.md``): :func:`load` a ``.mh`` model, :func:`analyze` it,
:func:`simulate` it (see :mod:`metah_py.api`). They are imported on first use, so that
``import metah_py`` (and every command) stays fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

__all__ = ["AnalysisConfig", "DiagnosticError", "__version__", "analyze", "load", "simulate"]

if TYPE_CHECKING:
    from metah_py.api import AnalysisConfig, DiagnosticError, analyze, load, simulate


def __getattr__(name: str) -> Any:
    if name in ("AnalysisConfig", "DiagnosticError", "analyze", "load", "simulate"):
        from metah_py import api

        return getattr(api, name)
    raise AttributeError(f"module 'metah_py' has no attribute {name!r}")
