"""Finding node implementations: ``implementation =>`` names, an ``--impl`` module, or
synthetic load.

Order, per node: ``--synthetic`` replaces every node; otherwise the node's (or the
execution-time process's) own ``implementation => "pkg.mod:fn"``; otherwise the
``--impl MODULE``: its ``IMPLEMENTATIONS`` mapping (``"process.node"`` or ``"process"``
-> function) if it has one, else a function named ``<process>_<node>`` (``<process>``
for a process without nodes). A node left without one is an error that names it.
"""

from __future__ import annotations

import importlib
import keyword
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from metah_py import codes
from metah_py.runtime.context import NodeContext
from metah_py.runtime.spec import ApplicationSpec, NodeSpec, ProcessSpec

__all__ = ["ImplementationError", "NodeFunction", "import_function", "resolve",
           "stub_name"]

NodeFunction = Callable[[NodeContext], None]


@dataclass(frozen=True)
class ImplementationError(Exception):
    """Nodes without a usable implementation (one message per node)."""

    problems: tuple[str, ...]
    code: str

    def __str__(self) -> str:
        return "; ".join(self.problems)


def stub_name(process: ProcessSpec, node: NodeSpec) -> str:
    """Conventional function name in an ``--impl`` module / generated ``nodes.py``
    (``<process>_<node>``, or ``<process>``; a keyword gets a trailing ``_``)."""
    name = process.name if not process.has_nodes else f"{process.name}_{node.name}"
    return name + "_" if keyword.iskeyword(name) or keyword.issoftkeyword(name) else name


def import_function(name: str) -> NodeFunction:
    """The function ``"package.module:function"`` (``ImportError``/``AttributeError``)."""
    module, _, attr = name.partition(":")
    fn = getattr(importlib.import_module(module), attr)
    if not callable(fn):
        raise TypeError(f"{name} is not callable")
    return fn  # type: ignore[no-any-return]


def resolve(app: ApplicationSpec, impl: str | None, synthetic: bool
            ) -> dict[tuple[str, str], NodeFunction | None]:
    """``(process, node) -> function``; ``None`` means synthetic load. Raises
    :class:`ImplementationError` listing every node that has none."""
    out: dict[tuple[str, str], NodeFunction | None] = {}
    if synthetic:
        return {(p.name, n.name): None for p in app.processes for n in p.nodes}
    module = None
    table: Mapping[str, object] = {}
    problems: list[str] = []
    code = codes.NO_IMPLEMENTATION.code
    if impl is not None:
        try:
            module = importlib.import_module(impl)
        except Exception as exc:
            raise ImplementationError((f"--impl {impl}: cannot import: "
                                       f"{type(exc).__name__}: {exc}",),
                                      codes.IMPORT_IMPLEMENTATION.code) from None
        raw = getattr(module, "IMPLEMENTATIONS", None)
        if isinstance(raw, Mapping):
            table = raw
    for p in app.processes:
        for n in p.nodes:
            key = p.name if not p.has_nodes else f"{p.name}.{n.name}"
            if n.implementation is not None:
                try:
                    out[(p.name, n.name)] = import_function(n.implementation)
                except Exception as exc:
                    problems.append(f"{key}: implementation {n.implementation} cannot be "
                                    f"imported: {type(exc).__name__}: {exc}")
                    code = codes.IMPORT_IMPLEMENTATION.code
                continue
            fn: object = None
            if module is not None:
                fn = table.get(key) if table else getattr(module, stub_name(p, n), None)
            if callable(fn):
                out[(p.name, n.name)] = fn
            else:
                problems.append(f"{key} has no implementation")
    if problems:
        raise ImplementationError(tuple(problems), code)
    return out
