"""The one place that finds bundled data: ``metamodel/`` (grammars), ``generators/``
(templates) and ``models/`` (the example models and their profiles, ``metah examples``).

In a wheel they live in ``metah_py/_bundled/`` (hatchling ``sources`` mapping); in a
checkout, and in an editable install (which copies nothing), they are the top-level
folders next to the package. The bundled folder is tried first (directly, and through
``importlib.resources`` for other loaders) so an installed wheel never reads from a
stray checkout.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


@cache
def _root(kind: str) -> Path:
    bundled_dir = _PACKAGE_DIR / "_bundled" / kind
    if bundled_dir.is_dir():  # an installed wheel: what importlib.resources would find
        return bundled_dir
    if not _PACKAGE_DIR.is_dir():
        # a package not imported from a folder: ask its loader (importing
        # importlib.resources costs ~10 ms of a start, so only here)
        from importlib import resources

        bundled = resources.files("metah_py") / "_bundled" / kind
        if bundled.is_dir():
            return Path(str(bundled))
    checkout = _PACKAGE_DIR.parent / kind
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(f"metah-py installation is incomplete: no {kind}/ data found")


def metamodel_dir() -> Path:
    """Folder holding the textX grammars (``*.tx``)."""
    return _root("metamodel")


def generators_dir() -> Path:
    """Folder holding the Jinja2 templates."""
    return _root("generators")


def models_dir() -> Path:
    """Folder holding the bundled example models (``*.mh``, ``lib/``, ``profiles/``)."""
    return _root("models")


def grammar(name: str) -> Path:
    """Path of grammar ``name`` (e.g. ``"metah.tx"``)."""
    return metamodel_dir() / name


def template_dir(kind: str) -> Path:
    """Folder of one template family (``"graphviz"``, ``"report"``, ``"runtime"``: the
    generated asyncio runtime's package templates)."""
    return generators_dir() / kind
