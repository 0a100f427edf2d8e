"""``metah gen runtime``: the generated Python runtime package of one application.

The package is data (the wiring: :mod:`metah_py.runtime.spec` constructors with every
figure the analysis computed) plus an entry point; the executive it drives is the support
library :mod:`metah_py.runtime`. ``metah run`` executes exactly this generated wiring
(imported from memory). Templates: ``generators/runtime/*.py.j2``; every model string is
emitted as a Python literal and every identifier checked (:func:`python_environment`).
"""

from __future__ import annotations

from dataclasses import dataclass

from metah_py.generate.templates import py_ident, python_environment
from metah_py.lang.times import format_time
from metah_py.runtime.loader import stub_name
from metah_py.runtime.spec import ApplicationSpec

__all__ = ["NodeStub", "node_stubs", "package_name", "runtime_package"]


def package_name(app: ApplicationSpec) -> str:
    """The generated package's name: the application's name as an identifier."""
    return str(py_ident(app.name))


def runtime_package(app: ApplicationSpec, package: str | None = None) -> dict[str, str]:
    """``{relative path: text}`` of the package (deterministic)."""
    pkg = package or package_name(app)
    env = python_environment()
    ctx = {"app": app, "package": pkg}
    return {f"{pkg}/{name}": env.get_template(f"{name}.j2").render(ctx)
            for name in ("__init__.py", "__main__.py", "wiring.py")}


@dataclass(frozen=True)
class NodeStub:
    function: str
    key: str
    title: str
    inputs: str
    outputs: str
    reads: tuple[str, ...]
    writes: tuple[str, ...]
    emits: tuple[str, ...]


def _stubs(app: ApplicationSpec) -> list[NodeStub]:
    out: list[NodeStub] = []
    used: set[str] = set()
    for p in app.processes:
        ins = [x for x in p.ports if x.direction == "in"]
        outs = [x for x in p.ports if x.direction == "out"]
        for i, n in enumerate(p.nodes):
            fn = str(py_ident(stub_name(p, n)))
            base, k = fn, 2
            while fn in used:
                fn, k = f"{base}_{k}", k + 1
            used.add(fn)
            first, last = i == 0, i == len(p.nodes) - 1
            where = (f"process {p.name}" if not p.has_nodes
                     else f"node {n.name} of process {p.name} ({i + 1} of {len(p.nodes)})")
            title = (f"{where}: declared {format_time(n.worst_ns)} every "
                     f"{format_time(p.period_ns)}.")
            out.append(NodeStub(
                fn, p.name if not p.has_nodes else f"{p.name}.{n.name}", title,
                ", ".join(f"{x.name} ({x.kind} {x.type})" for x in ins),
                ", ".join(f"{x.name} ({x.kind} {x.type})" for x in outs),
                tuple(x.name for x in ins) if first else (),
                tuple(x.name for x in outs if not x.is_event) if last else (),
                tuple(x.name for x in outs if x.is_event) if last else ()))
    return out


def node_stubs(app: ApplicationSpec) -> str:
    """The ``nodes.py`` skeleton: one typed function per node and the
    ``IMPLEMENTATIONS`` table that ``--impl nodes`` reads."""
    return python_environment().get_template("nodes.py.j2").render(
        {"app": app, "stubs": _stubs(app)})
