"""Python implementations of MissionLab primitives, as node functions of the runtime.

Importing this package registers every primitive (``REGISTRY``: CNL procedure name ->
:class:`~metah_py.behaviors.node.Primitive`). The generated FSA procedures
(``<fsa>_proc``) are all implemented by :func:`metah_py.behaviors.fsa.fsa`.
``docs/robot.md`` has one entry per primitive and the coverage of the shared corpus.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from metah_py.behaviors import (  # noqa: F401 (register)
    actuators,
    motor,
    perception,
    planning,
    triggers,
)
from metah_py.behaviors.fsa import fsa
from metah_py.behaviors.node import REGISTRY, BehaviorError, Primitive, missing

FSA_IMPLEMENTATION = f"{fsa.__module__}:{fsa.__name__}"
FSA_KEY = "<FSA>"  # how coverage tables name the generated FSA procedures

__all__ = ["FSA_IMPLEMENTATION", "FSA_KEY", "REGISTRY", "BehaviorError", "Coverage", "Primitive",
           "coverage", "implementation", "missing"]


def implementation(proc: str, generated: bool = False) -> str | None:
    """The ``implementation =>`` string of a CNL procedure (``generated``: a procedure the
    network itself defines, i.e. an FSA), or ``None`` if the library lacks it."""
    if generated:
        return FSA_IMPLEMENTATION
    p = REGISTRY.get(proc)
    return p.implementation if p is not None else None


@dataclass(frozen=True, slots=True)
class Coverage:
    """Procedures used vs implemented (FSA procedures counted once as ``<FSA>``)."""

    used: dict[str, int]  # procedure -> number of nodes
    implemented: tuple[str, ...]
    missing: tuple[str, ...]

    @property
    def nodes_total(self) -> int:
        return sum(self.used.values())

    @property
    def nodes_implemented(self) -> int:
        return sum(n for p, n in self.used.items() if p not in self.missing)

    def line(self) -> str:
        return (f"behaviour coverage: {len(self.implemented)}/{len(self.used)} procedures, "
                f"{self.nodes_implemented}/{self.nodes_total} nodes implemented"
                + (f"; missing: {', '.join(self.missing)}" if self.missing else ""))


def coverage(nodes: Iterable[tuple[str, bool]]) -> Coverage:
    """Coverage of ``(procedure, generated)`` pairs, one per node."""
    used: dict[str, int] = {}
    for proc, generated in nodes:
        key = FSA_KEY if generated else proc
        used[key] = used.get(key, 0) + 1
    impl = tuple(sorted(p for p in used if p == FSA_KEY or p in REGISTRY))
    miss = tuple(sorted(p for p in used if p != FSA_KEY and p not in REGISTRY))
    return Coverage(dict(sorted(used.items())), impl, miss)
